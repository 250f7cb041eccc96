"""The public Python API: what ``fuzzyslip`` exports (``fuzzyslip.__all__``), one module per idea:
:mod:`.scenario` (the :class:`Scenario`), :mod:`.run` (runs and logs read back), :mod:`.result`
(:class:`Result`), :mod:`.studies` (sweep, calibrate, compare plants), :mod:`.fmus` (build, SSP)."""
