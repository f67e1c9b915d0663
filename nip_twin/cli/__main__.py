"""``python -m nip_twin.cli``: the same as ``nip-twin``."""

import sys

from . import main

sys.exit(main())
