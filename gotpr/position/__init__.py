"""Where exactly: map geometry at query time, position refinement, distinct answers."""
