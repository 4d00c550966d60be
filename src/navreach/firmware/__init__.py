"""C emitter: the reachable sets and the robust controller as a self-contained C99 module.

See ``docs/firmware.md`` for the generated interface, the rounding margins and the cycle
model of the report.  The stages, one module each: ``tables`` (the numbers the C stores),
``cost`` (the cycle model and the report), ``render`` (the C text, from the templates that
``template`` loads out of ``templates/``), ``modes`` (one controller per discrete mode),
``course`` (an obstacle course, stage by stage), ``heights`` (apex-height modes, height by
height), ``courseheights`` (a course with apex heights, per stage and height), ``emit``
(the files), and ``emulation`` (a bare-metal harness for QEMU, used by the tests).
"""

from .emit import FirmwareError, FirmwareExport, export_firmware
from .tables import FirmwareTables, build_tables

__all__ = ["FirmwareError", "FirmwareExport", "FirmwareTables", "build_tables", "export_firmware"]
