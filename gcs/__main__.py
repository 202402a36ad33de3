"""`python -m gcs ...`: the same as the `aerograsp` console script (`gcs.cli.main`); campaigns fly runs this way."""

import sys

from gcs.cli import main

sys.exit(main())
