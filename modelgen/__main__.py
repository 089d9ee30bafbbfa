"""``python -m modelgen``: the same as the ``modelgen`` command."""
import sys

try:
    from .cli import main
except KeyboardInterrupt:   # Ctrl-C while the command loads: the same one line as later
    print("\nmodelgen: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
