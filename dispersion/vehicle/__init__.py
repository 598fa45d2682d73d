"""Linear vehicle model: rigid body, actuator, autopilot, slosh, bending.

See :mod:`dispersion.vehicle.assembly` for the equations and sign convention.
"""
from dispersion.vehicle.assembly import (
    Controller, Descriptor, Loop, StateLayout, autopilot_controller, open_loop, plant_descriptor,
)
from dispersion.vehicle.parameters import batch_parameters
from dispersion.vehicle.transfer import vehicle_transfer

__all__ = ["Controller", "Descriptor", "Loop", "StateLayout", "autopilot_controller",
           "batch_parameters", "open_loop", "plant_descriptor", "vehicle_transfer"]
