"""C emitter: the reachable sets and the robust controller as a self-contained C99 module.

See ``docs/firmware.md`` for the generated interface, the rounding margins and the cycle
model of the report.
"""

from .emit import FirmwareError, FirmwareExport, build_tables, export_firmware

__all__ = ["FirmwareError", "FirmwareExport", "build_tables", "export_firmware"]
