"""Offline analysis of recorded runs: ISO 230-4 circular test (chapter §7)."""
