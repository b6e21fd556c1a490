"""``python -m rx150_env.cli``: the ``rx150`` command."""

import sys

from rx150_env.cli import main

sys.exit(main())
