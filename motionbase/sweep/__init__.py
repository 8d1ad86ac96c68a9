"""Sweeps: one base run (a hydraulic closed loop, a cue run, a rotary-rig run) under many parameter variations.

:mod:`~motionbase.sweep.run_kind` is the contract between the engine and the runs it evaluates;
:mod:`~motionbase.sweep.kinds` is the registry of built-in run kinds; the spec, the seeded draws and
the Dask engine that evaluates variants as independent tasks and streams them to ``variants.parquet``
are the package's other modules.
"""
