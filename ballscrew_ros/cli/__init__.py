"""Thin argparse shells for the ``python -m ballscrew_ros <command>`` tools; the work lives in the library."""
