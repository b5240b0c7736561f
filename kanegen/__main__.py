"""``python3 -m kanegen``: the command line (:func:`kanegen.cli.main`)."""
import sys

from .cli import main

sys.exit(main())
