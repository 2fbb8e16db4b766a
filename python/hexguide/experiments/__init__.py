"""Experiments and scenarios, each a `hexguide run NAME` subcommand (see hexguide.cli)."""
