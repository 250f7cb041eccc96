"""The paper's layer: its scenarios (:mod:`.scenarios`), FMI runs of our models with the quality
indices read back (:mod:`.run`, :mod:`.indices`, :mod:`.log_indices`), the in-process oracle on
the math core (:mod:`.inprocess`), the run summary
(:mod:`.summary`), the report and its figures (:mod:`.report`), the reproduction of the
paper's experiment (:mod:`.reproduce`) and the Foxglove layout (:mod:`.foxglove_layout`).
Internal: the public names are those of :mod:`fuzzyslip`."""
