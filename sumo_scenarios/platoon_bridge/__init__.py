"""platoon_bridge: drive SUMO vehicles with the platoon car-following server over gRPC.

Modules: ``client`` (sessions, batched columnar Step), ``sim`` (libsumo / TraCI), ``replay``,
``scenario``, ``regress``, ``bench``, ``data`` (the evaluation windows, from ``platoon data
windows``), ``errors`` (split by whether the run can continue), ``server`` (a local ``platoon
serve``), ``resources`` (the shipped scenarios in a checkout or an installed copy), ``stubs`` (the
generated gRPC stubs). Command line: ``platoon-bridge --help`` (installed) or ``python3 -m
platoon_bridge --help``.
"""

__version__ = "0.1.0"
