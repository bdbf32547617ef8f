"""Stored files: atomic writes and locks, engine runs and summaries, and what made a result."""
