"""The ``[daq]`` table: the Linux real-time target (``codegen build --daq linux``, ``codegen daq run``).

Every field is optional; a design without the table runs on the ``sim`` backend with the
defaults. Fields::

    [daq]
    priority = 80                 # SCHED_FIFO priority of the loop, 1..99 (taken when permitted)
    cpu = -1                      # CPU the loop is pinned to; -1: not pinned
    max_speed = 2.0               # measured units per second (for an encoder_speed sensor, whose measured
                                  # output is a speed: its largest): the fastest the measured output can
                                  # move; a counter reading that moves farther in one period sets
                                  # CG_DAQ_STATUS_ENCODER_JUMP. Default: twice the fastest the nominal plant
                                  # moves under the full command (codegen.daq.emit.physical_max_speed)

    [daq.comedi]                  # the comedi backend (libcomedi): the card's subdevices and channels
    device = "/dev/comedi0"       # the comedi device file
    counter = { subdevice = 2, channel = 0 }            # encoder sensors: the counter of the measured output
    analog_in = { subdevice = 0, channel = 0, range = 0 }   # adc sensor: its input; otherwise optional,
                                                             # logged (an accelerometer near the payload)
    analog_out = { subdevice = 1, channel = 0, range = 0 }  # dac actuator: the amplifier's input

The device path reaches the generated C as a string literal: it must be an absolute path of
letters, digits and ``_ . / -`` (no ``..``), at most 64 characters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from codegen.design.reader import Reader

__all__ = ["DaqSpec", "ComediSpec", "ComediChannel", "parse_daq", "DEVICE_PATTERN"]

DEVICE_PATTERN = r"/(?!.*\.\.)[A-Za-z0-9_./-]{1,63}"
MAX_SUBDEVICE = 255
MAX_CHANNEL = 65535
MAX_CPU = 1023          # CG_DAQ_MAX_CPU in templates/daq/cg_daq.h (a cpu_set_t's 1024 CPUs)


@dataclass(frozen=True)
class ComediChannel:
    """One channel of a comedi subdevice (``range``: index into the subdevice's range table)."""

    subdevice: int
    channel: int
    range: int = 0


@dataclass(frozen=True)
class ComediSpec:
    """``[daq.comedi]``: the device file and the channels of the sensor, the actuator and the logged input."""

    device: str = "/dev/comedi0"
    counter: ComediChannel = field(default_factory=lambda: ComediChannel(2, 0))
    analog_in: ComediChannel | None = None
    analog_out: ComediChannel = field(default_factory=lambda: ComediChannel(1, 0))


@dataclass(frozen=True)
class DaqSpec:
    """``[daq]``: scheduling of the real-time loop and the encoder plausibility limit."""

    priority: int = 80
    cpu: int = -1
    max_speed: float | None = None
    comedi: ComediSpec = field(default_factory=ComediSpec)


def _channel(r: Reader, key: str, default: ComediChannel | None) -> ComediChannel | None:
    t = r.section(key, required=False)
    if t is None:
        return default
    sub = t.integer("subdevice", ge=0, le=MAX_SUBDEVICE)
    chan = t.integer("channel", ge=0, le=MAX_CHANNEL)
    rng = t.integer("range", ge=0, le=MAX_CHANNEL, default=0)
    if sub is None or chan is None or rng is None:
        return default
    return ComediChannel(sub, chan, rng)


def parse_daq(r: Reader | None, measured_unit: str) -> DaqSpec:
    """``[daq]`` of the document (the defaults when absent); problems go to the reader's list."""
    if r is None:
        return DaqSpec()
    d = DaqSpec()
    priority = r.integer("priority", ge=1, le=99, default=d.priority)
    cpu = r.integer("cpu", ge=-1, le=MAX_CPU, default=d.cpu)
    max_speed = r.number("max_speed", unit=f"{measured_unit}/s", gt=0.0, le=1e9, default=None)
    comedi = d.comedi
    c = r.section("comedi", required=False)
    if c is not None:
        device = c.string("device", default=comedi.device, pattern=DEVICE_PATTERN,
                          what="an absolute device path of letters, digits and _ . / - (no ..), at most 64 "
                               "characters")
        comedi = ComediSpec(device=device or comedi.device, counter=_channel(c, "counter", comedi.counter) or
                            comedi.counter, analog_in=_channel(c, "analog_in", None),
                            analog_out=_channel(c, "analog_out", comedi.analog_out) or comedi.analog_out)
    return DaqSpec(priority=priority if priority is not None else d.priority,
                   cpu=cpu if cpu is not None else d.cpu, max_speed=max_speed, comedi=comedi)
