"""Map scene graphs: cells, nodes, relation edges, node terms, their checks, and a city's
graphs loaded for scoring (:class:`~gotpr.scene.citygraphs.CityGraphs`)."""
