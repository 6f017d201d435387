"""``python -m maxload.cli``."""

import sys

from maxload.cli.main import main

sys.exit(main())
