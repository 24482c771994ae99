"""The query front: the ``Locator`` (parse, retrieve, refine, calibrate, ask) and its answers."""
