"""uavcoord planner: pure algorithms (no sockets, threads, pymavlink or viser).

Modules: scenario (SPEC 3), geodesy (local km frame <-> WGS-84), and the rendezvous
(Chapter 3) and surveillance (Chapter 4) planners.
"""
