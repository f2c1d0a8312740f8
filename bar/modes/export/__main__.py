"""``python -m bar.modes.export --update-docs | --check``."""

import sys

from bar.modes.export.docs import main

sys.exit(main())
