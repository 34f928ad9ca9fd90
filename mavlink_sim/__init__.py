"""Simulated kinematic fixed-wing vehicles as MAVLink 2 endpoints on UDP (SPEC 6).

Knows nothing of planner or gcs: any GCS (QGroundControl, MAVProxy, MAVSDK) can fly them.
"""
