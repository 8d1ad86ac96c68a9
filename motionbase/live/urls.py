"""Parsing the URL-like names of live sources and sinks (``udp://HOST:PORT?bits=10``).

Errors name the Python parameter the URL was passed as (``source``, ``sink``).

:func:`split_options` reads a query the way users type SimTools templates into
it, not the way a browser encodes forms: nothing is percent-decoded, ``+``
stays ``+``, ``#`` is an ordinary character (no fragment), and the query is
split only at an ``&`` that is followed by a *known* key and ``=``.  So
``udp://127.0.0.1:4123?format=#<Axis1a>&<Axis2a>+%20&bits=10`` has the format
``#<Axis1a>&<Axis2a>+%20`` and bits ``10``.  The one thing that cannot be
written inside a value is ``&KEY=`` for a known key.
"""

from __future__ import annotations

import math
import re
import socket
from collections.abc import Iterable
from urllib.parse import ParseResult

from motionbase.errors import ConfigError

__all__ = ["host_port", "listen_udp", "option_float", "query_float", "resolve_ipv4", "split_options"]


def host_port(url: ParseResult, option: str, default_port: int) -> tuple[str, int]:
    host = url.hostname or "127.0.0.1"
    try:
        port = default_port if url.port is None else url.port  # port 0 stays 0: the caller refuses it
    except ValueError:
        raise ConfigError(f"{option}: bad port in {url.geturl()!r}") from None
    return host, port


def query_float(query: dict, key: str, default: float, option: str) -> float:
    if key not in query:
        return default
    try:
        value = float(query[key][-1])
    except ValueError:
        raise ConfigError(f"{option}: {key} must be a number, got {query[key][-1]!r}") from None
    if not math.isfinite(value):
        raise ConfigError(f"{option}: {key} must be finite")
    return value


def option_float(options: dict[str, str], key: str, default: float, option: str) -> float:
    """A finite number from :func:`split_options`' result, ``default`` when absent."""
    return query_float({k: [v] for k, v in options.items()}, key, default, option)


def split_options(
    spec: str, keys: Iterable[str], option: str, free_text: Iterable[str] = ("format", "start", "stop")
) -> tuple[str, dict[str, str]]:
    """``"udp://h:p?format=A<Axis1a>&bits=10"`` → ``("udp://h:p", {"format": "A<Axis1a>", "bits": "10"})``.

    Splits at the first ``?``; then only at ``&KEY=`` for a ``KEY`` in ``keys``
    (module docstring).  Values are kept byte for byte.

    Raises
    ------
    ConfigError
        The query starts with an unknown key, a key is given twice, or a value
        that is not free text (``free_text``) contains ``&`` (an unknown key).
    """
    keys = tuple(keys)
    base, mark, query = spec.partition("?")
    if not mark or not query:
        return base, {}
    known = "|".join(re.escape(k) for k in sorted(keys, key=len, reverse=True))
    head = re.match(rf"(?:{known})=", query)
    if head is None:
        first = query.split("=", 1)[0] if "=" in query else query
        raise ConfigError(f"{option}: unknown option {first!r} in {spec!r} (known: {', '.join(keys)})")
    options: dict[str, str] = {}
    starts = [0] + [m.start() + 1 for m in re.finditer(rf"&(?=(?:{known})=)", query)]
    for begin, end in zip(starts, starts[1:] + [len(query) + 1]):
        key, _, value = query[begin : end - 1].partition("=")
        if key in options:
            raise ConfigError(f"{option}: {key} is given twice in {spec!r}")
        if key not in free_text and "&" in value:
            extra = value.split("&", 1)[1].split("=", 1)[0]
            raise ConfigError(f"{option}: unknown option {extra!r} in {spec!r} (known: {', '.join(keys)})")
        options[key] = value
    return base, options


def listen_udp(host: str, port: int, option: str) -> socket.socket:
    """A non-blocking UDP socket bound to ``host:port`` (0: a free port).

    Raises
    ------
    ConfigError
        The address cannot be bound (naming ``option``).
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise ConfigError(f"{option}: cannot listen on {host}:{port}: {err.strerror or err}") from None
    sock.setblocking(False)
    return sock


def resolve_ipv4(host: str, field: str) -> str:
    """The IPv4 address of ``host`` (a dotted quad as it is); ConfigError naming ``field`` and the host."""
    try:
        socket.inet_aton(host)
        parts = host.split(".")
        if len(parts) == 4 and all(p.isdigit() and int(p) <= 255 for p in parts):
            return host
    except OSError:
        pass
    try:
        return socket.gethostbyname(host)
    except (OSError, UnicodeError) as err:
        reason = getattr(err, "strerror", None) or err  # "Name or service not known", not "[Errno -2] ..."
        raise ConfigError(f"{field}: cannot resolve host {host!r}: {reason}") from None
