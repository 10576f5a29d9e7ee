"""``python -m blucy``: the command line."""

from blucy.cli import main

main()
