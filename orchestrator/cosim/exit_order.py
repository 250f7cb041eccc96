"""A known defect of FMUs made by pythonfmu, met in FMUs we did not build: their teardown at exit.

pythonfmu's library keeps its interpreter state in a namespace-scope ``std::shared_ptr``:
``exit()`` destroys it among the C exit handlers, and the library's destructor
(``finalizePythonInterpreter``, run later from ``_dl_fini``) then decrements the freed control
block again. The heap is corrupted, and about one process in fifteen that had run such an FMU
aborted at exit ("corrupted double-linked list", exit 134) after its work and its log were
complete. Our own pythonfmu FMUs carry the fix in their status shim (docs/fmus.md, "Further
pythonfmu 0.7 defects"); for an FMU of anyone else whose library exports
``finalizePythonInterpreter``, the engine registers that function as a C exit handler right after
the library is loaded: exit handlers run in reverse order of registration, so it runs while the
pointer is alive and releases the state once, and the later calls find it empty. The function
stays loaded: pythonfmu's library has ``STB_GNU_UNIQUE`` symbols and is never unloaded.
"""

from __future__ import annotations

import ctypes
import sys

_REGISTERED: set[int] = set()  # the addresses handed to atexit (one per library, however many FMUs)


def release_pythonfmu_in_order(library) -> bool:
    """For a loaded FMU ``library`` (a ctypes library) made by pythonfmu: its interpreter state is
    released at exit before the destructor that would free it twice. Whether it was pythonfmu's."""
    try:
        finalize = library.finalizePythonInterpreter
    except AttributeError:
        return False
    if not sys.platform.startswith("linux"):
        return True  # the defect is ELF's exit order (C exit handlers, then _dl_fini)
    address = ctypes.cast(finalize, ctypes.c_void_p).value
    if address is not None and address not in _REGISTERED:
        # glibc's atexit is a static stub around __cxa_atexit(function, argument, dso handle);
        # no dso handle: an exit handler of the program, run at exit() in reverse order
        register = ctypes.CDLL(None).__cxa_atexit
        register.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        register.restype = ctypes.c_int
        if register(address, None, None) == 0:
            _REGISTERED.add(address)
    return True
