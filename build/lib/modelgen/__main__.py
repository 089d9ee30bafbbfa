"""``python -m modelgen``: the same as the ``modelgen`` command."""
import sys

from .cli import main

sys.exit(main())
