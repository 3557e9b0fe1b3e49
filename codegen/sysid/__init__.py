"""Vibration modes identified from a recorded trace (:mod:`~codegen.sysid.modes`), read and validated by
:mod:`~codegen.sysid.trace`. Engines only: no command line, no design file."""

from codegen.sysid.modes import Identification, IdentifiedMode, identify_modes
from codegen.sysid.trace import Trace, read_trace, trace_from_arrays

__all__ = ["identify_modes", "Identification", "IdentifiedMode", "Trace", "read_trace", "trace_from_arrays"]
