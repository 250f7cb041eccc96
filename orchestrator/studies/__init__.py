"""Studies of many runs on the engine's executors: parameter sweeps (:mod:`.sweep`), calibration
(:mod:`.calibrate`), the robustness sweep and parameter box (:mod:`.robustness`), one scenario
with several plants (:mod:`.compare`). Internal: the public names are those of :mod:`fuzzyslip`."""
