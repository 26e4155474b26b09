"""quadlab.experiments: comparisons, figures, benchmarks and the ``quadlab`` command line."""
