"""Our models in the engine: their names and roles (:mod:`.catalogue`), their FMUs built from
the math core (:mod:`.build` with pythonfmu, :mod:`.native` the C twins), the plant contract
(:mod:`.contract`), the C tool chain and host
(:mod:`.native_host`) and the small C FMUs of the engine's tests (:mod:`.trivial_fmus`).
Internal: the public names are those of :mod:`fuzzyslip`."""
