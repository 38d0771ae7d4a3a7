"""platoon_bridge: drive SUMO vehicles with the platoon car-following server over gRPC.

Modules: ``client`` (sessions, batched columnar Step), ``sim`` (libsumo / TraCI), ``replay``,
``scenario``, ``regress``, ``bench``, ``data`` (the evaluation windows), ``metrics``,
``errors`` (split by whether the run can continue), ``server`` (a local ``platoon serve``),
``stubs`` (the generated gRPC stubs). Command line: ``python3 -m platoon_bridge --help``.
"""

__version__ = "0.1.0"
