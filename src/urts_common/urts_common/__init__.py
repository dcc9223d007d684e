"""urts_common."""
