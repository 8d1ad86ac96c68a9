"""The live dashboard of ``motionbase drive``: the rig in 3D, its stroke use, telemetry health, loop statistics,
the safety mode and Pause / Park / E-stop, in a browser, while the loop runs.

::

    loop process                                  dashboard process (spawned, its own GIL)
    ────────────                                  ─────────────────────────────────────────
    drive(..., monitor=Dashboard)                 aiohttp on HOST:PORT
      every tick:  monitor.poll()  ─ 2 reads ─┐    GET /            dashboard.html (+ /static/*.js, css)
      every 1/30 s: monitor.publish() ─ seqlock ┼─→  GET /scene.json  the rig's static scene geometry
                        shared memory          │    WS  /ws          token first, then JSON state at 30 Hz
                                               └──  POST /api/command  token + Origin + Host checked

- :mod:`~motionbase.live.dashboard.snapshot`: the shared-memory layout, the loop's writer (a seqlock, a few
  µs at the display rate, never a lock) and the command word the server writes and the loop reads.
- :mod:`~motionbase.live.dashboard.server`: the web server, run in its own process so that its Python never
  holds the loop's GIL; the loop never waits on it.
- :mod:`~motionbase.live.dashboard.process`: :func:`~motionbase.live.dashboard.process.start_dashboard`,
  which binds the socket, spawns the server and returns the monitor ``drive`` is given.
"""
