"""CLI subcommands; each module defines ``register(subparsers)`` (see hmadem.cli)."""
