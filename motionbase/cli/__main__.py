"""``python -m motionbase.cli``."""

from motionbase.cli import main

main()
