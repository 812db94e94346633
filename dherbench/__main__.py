"""`python -m dherbench` is the `dherbench` command."""

from .cli import main

main()
