"""Controllers that make the simulated humanoid follow a target pose, and the simulation they drive."""

from embodied_pose.control.controller import (
    ControlCorrection,
    ControlInfo,
    Controller,
    ControllerConfig,
    ModelBasedController,
)
from embodied_pose.control.simulation import ContactSummary, Simulation, SimulationError, substeps_for

__all__ = [
    "ContactSummary", "ControlCorrection", "ControlInfo", "Controller", "ControllerConfig", "ModelBasedController",
    "Simulation", "SimulationError", "substeps_for",
]
