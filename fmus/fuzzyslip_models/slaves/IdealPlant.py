"""IdealPlant FMU slave: registers the component's variables and delegates (fmi_slave.py)."""

# pythonfmu's C loader finds the slave class by the text "class <Name>(Fmi2Slave):".
from fuzzyslip_models.fmi_slave import ComponentSlave as Fmi2Slave
from fuzzyslip_models.fmi_slave import pin_module_globals

pin_module_globals(globals())


class IdealPlant(Fmi2Slave):
    component = "IdealPlant"
