"""fuzzyslip.cosim: a generic FMI 2.0 and 3.0 co-simulation engine on fmpy.

A system (:mod:`.system`: what is connected), algorithms (:mod:`.algorithm`: how it steps), an
execution (:mod:`.execution`: the lifecycle), observers (:mod:`.mcap_log`: read-only) and
manipulators (:mod:`.manipulators`: events); scenarios (:mod:`.scenario`), the FMU layer
(:mod:`.fmu`, :mod:`.fmu_info`), logs (:mod:`.log_reader`, :mod:`.csv_export`), SSP
(:mod:`.ssp`) and executors for studies (:mod:`.executors`). It knows nothing of the paper.
"""
