"""From a run's columns to numbers (metrics) and from numbers to claims (verdict)."""
