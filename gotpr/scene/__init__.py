"""Map scene graphs: cells, nodes, relation edges, node terms and their checks."""
