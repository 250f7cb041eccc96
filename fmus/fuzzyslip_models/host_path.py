"""What a Python slave must give back to the interpreter it runs in.

pythonfmu (and pythonfmu3) put the FMU's ``resources`` folder first on ``sys.path`` at
every instantiation, to import the slave script and the packages shipped beside it, and
never take it out. In a Python host (fmpy, our master, a notebook) that interpreter is the
host's own: every later import, and every process it spawns (which inherits
``sys.path``), would then find our packages in an FMU's folder, a partial copy that may be
gone by then, before an installed copy (always, for an editable install, whose finder
comes after every ``sys.path`` entry). Once the slave is constructed its modules are
imported (later imports inside a package follow the package's own path), so the slave
takes the entry out again.
"""

from __future__ import annotations

import sys
from pathlib import Path


def forget_resources_path(resources: str | None) -> None:
    """Take ``resources`` off ``sys.path`` if it is an extracted FMU's resources folder.

    pythonfmu's builder also constructs the slave, with the script's own folder as
    ``resources``, and removes that entry itself afterwards: that one is left to it.
    """
    if not resources:
        return
    folder = Path(resources)
    if folder.name != "resources" or not (folder.parent / "modelDescription.xml").is_file():
        return
    while resources in sys.path:
        sys.path.remove(resources)
