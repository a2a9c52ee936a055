"""``python -m ipoa`` is the ``ipoa`` command."""

import sys

from .cli import main

sys.exit(main())
