"""uavcoord GCS: the flight executive joining planner and MAVLink vehicles (SPEC 7-9)."""
