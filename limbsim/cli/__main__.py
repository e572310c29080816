"""``python -m limbsim.cli``: the ``limbsim`` command."""

from limbsim.cli import main

if __name__ == "__main__":  # not when a worker process imports this module again
    raise SystemExit(main())
