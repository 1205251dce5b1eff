"""``python -m meancrft_rl.zoo <run folder> <name> --command "..."``: add a shipped model."""

from . import main

main()
