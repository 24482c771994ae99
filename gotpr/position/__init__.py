"""Where exactly: positions, uncertainty and confidence of an answer (issue 16)."""
