"""The Linux DAQ target: the generated controller in a real-time loop on a target computer.

:mod:`codegen.daq.emit` writes the loop's files beside the controller's (``codegen build --daq
linux``); :mod:`codegen.daq.build` compiles them; :mod:`codegen.daq.sim` runs the loop against
the nonlinear plant in another process; :mod:`codegen.daq.replay` proves a run's record against
the Python reference; :mod:`codegen.daq.abi` drives the shared library through ctypes.
"""
