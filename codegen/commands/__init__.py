"""Sub-commands of the ``codegen`` CLI, one module each.

Each module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args, out) -> int`` where ``out`` prints a JSON-able object. They are
listed here in the order ``codegen --help`` shows them.
"""

from codegen.commands import build, check, daq, design, identify, new, report, simulate, study, verify

REGISTRY = {
    "new": new,
    "design": design,
    "simulate": simulate,
    "study": study,
    "identify": identify,
    "build": build,
    "verify": verify,
    "daq": daq,
    "check": check,
    "report": report,
}
