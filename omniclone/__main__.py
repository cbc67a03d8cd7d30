"""`python -m omniclone`: the same as the `omniclone` command."""

import sys

from omniclone.cli import main

sys.exit(main())
