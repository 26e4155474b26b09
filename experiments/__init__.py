"""quadlab.experiments: the core chain from a map to a flight-ready trajectory and its
comparisons (``pipeline``, ``flight_ready``, ``combos``, ``compare``, ``sweep``,
``regression``, ``results``, ``figures``, ``warmup``), with three sub-packages on top of it:
``cli`` (the ``quadlab`` command line), ``scripts`` (experiment scripts run with
``python3 -m``) and ``benchmarks`` (speed and memory against peers)."""
