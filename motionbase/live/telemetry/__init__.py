"""Live telemetry: simulator packets decoded into SI samples, received over UDP.

``sample``
    :class:`TelemetrySample`, the decoded sample, and :func:`samples_to_motion`.
``xplane``
    X-Plane RREF subscriptions (request builder, answer decoder, a client that
    re-subscribes after silence) and the legacy DATA packet.
``fgnetfdm``
    FlightGear native net-FDM (``FGNetFDM`` v24/v25) decoder and v24 encoder,
    as sent by FlightGear and by JSBSim's ``<output type="FLIGHTGEAR">``.
``udp``
    :class:`UdpReceiver`, a non-blocking receiver with a budget per poll, a sender lock, a
    spoof-proof timeline and counters; :func:`parse_accept_from`.
``plausibility``
    What no aircraft can do: :func:`plausible`, :func:`reason` (checked before any decoder state changes).
``channels``
    The one table of X-Plane channels (RREF datarefs, DATA slots): unit, sign, sources.
"""

from motionbase.live.telemetry.channels import CHANNELS, Channel
from motionbase.live.telemetry.fgnetfdm import FGNetFDM, FGNetFDMDecoder
from motionbase.live.telemetry.plausibility import plausible, reason
from motionbase.live.telemetry.sample import IMPLAUSIBLE, NO_SAMPLE, TelemetrySample, samples_to_motion
from motionbase.live.telemetry.udp import ReceiverStats, Timeline, UdpReceiver, parse_accept_from
from motionbase.live.telemetry.xplane import (
    XPLANE_11_DATA,
    XPLANE_12_DATA,
    DataDecoder,
    DataLayout,
    LayoutCheck,
    RrefDecoder,
    RrefSubscription,
    XPlaneRrefClient,
    data_layout,
)

__all__ = [
    "CHANNELS",
    "Channel",
    "DataDecoder",
    "DataLayout",
    "IMPLAUSIBLE",
    "LayoutCheck",
    "FGNetFDM",
    "FGNetFDMDecoder",
    "NO_SAMPLE",
    "ReceiverStats",
    "RrefDecoder",
    "RrefSubscription",
    "TelemetrySample",
    "Timeline",
    "UdpReceiver",
    "XPLANE_11_DATA",
    "XPLANE_12_DATA",
    "XPlaneRrefClient",
    "data_layout",
    "parse_accept_from",
    "plausible",
    "reason",
    "samples_to_motion",
]
