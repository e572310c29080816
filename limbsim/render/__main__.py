"""``python -m limbsim.render``: the command is limbsim.cli's (``limbsim render``); this package draws."""

import sys

sys.exit("python -m limbsim.render is now `limbsim render ...` (or python -m limbsim.cli "
         "render ...), with the same options.")
