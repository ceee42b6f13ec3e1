"""``python -m pspb_codegen``: see :mod:`pspb_codegen.cli`."""

import sys

from .cli import main

sys.exit(main())
