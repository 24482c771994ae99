"""The graph-transformer embedder: network, training data, training, checkpoints."""
