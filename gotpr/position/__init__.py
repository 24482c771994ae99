"""Where exactly: map geometry at query time, position refinement, distinct answers,
and the calibrated confidence of the top answer (:mod:`gotpr.position.calibration`)."""
