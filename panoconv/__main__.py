"""``python -m panoconv``: the same as the ``panoconv`` command."""

import sys

from panoconv_cli.entry import main

sys.exit(main())
