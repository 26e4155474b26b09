"""Experiment scripts, each run as ``python3 -m quadlab.experiments.scripts.NAME``: the
budget calibration (``calibrate_budget``), the generated-maze study (``generated_mazes``),
the report's maze experiment (``report_maze``, also behind ``quadlab compare --report``) and
the firmware-loop report (``firmware_report``)."""
