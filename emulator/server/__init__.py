"""The emulator as an HTTP service (FastAPI); a thin layer over :class:`emulator.cell.Cell`."""
