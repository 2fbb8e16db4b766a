"""Benchmarks, each a `hexguide bench NAME` subcommand (see hexguide.cli).

Machines are shared and noisy: every benchmark measures hexguide and its reference peers in the
same run and reports medians and ratios, not absolute targets alone.
"""
