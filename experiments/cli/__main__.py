"""``python -m quadlab.experiments.cli``: the ``quadlab`` command."""

import sys

from quadlab.experiments.cli.main import main

sys.exit(main())
