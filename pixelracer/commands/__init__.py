"""Subcommands of the `pixelracer` CLI."""
