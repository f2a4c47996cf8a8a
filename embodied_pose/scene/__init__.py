"""Scene geometry: primitives, signed distances, occupancy grid, scene files, MuJoCo scene.

World frame: right-handed, z up, metres; the floor is the half-space z <= 0 and is part of
every scene loaded from a file or built in.
"""

from .builtin import BUILTIN_SCENES, builtin_scene
from .io import (
    load_mjcf_scene,
    load_scene,
    save_scene,
    scene_from_dict,
    scene_from_mjcf,
    scene_to_dict,
)
from .mujoco_scene import CONTACT, TIMESTEP, assemble_model_xml, scene_to_mjcf, scene_worldbody_element
from .occupancy import grid_offsets, grid_points, heading_rotation, occupancy_from_sdf, occupancy_grid
from .primitives import (
    Box,
    Capsule,
    Cylinder,
    Primitive,
    Scene,
    SceneError,
    Sphere,
    frame_with_z_axis,
    matrix_to_quat,
    quat_to_matrix,
    yaw_matrix,
)
from .sdf import (
    CompiledScene,
    box_sdf,
    capsule_sdf,
    compile_scene,
    cylinder_sdf,
    floor_sdf,
    primitive_sdf,
    primitive_sdfs,
    scene_sdf,
    scene_sdf_without_floor,
    sphere_sdf,
)

__all__ = [
    "BUILTIN_SCENES",
    "CONTACT",
    "TIMESTEP",
    "Box",
    "Capsule",
    "CompiledScene",
    "Cylinder",
    "Primitive",
    "Scene",
    "SceneError",
    "Sphere",
    "assemble_model_xml",
    "box_sdf",
    "builtin_scene",
    "capsule_sdf",
    "compile_scene",
    "cylinder_sdf",
    "floor_sdf",
    "frame_with_z_axis",
    "grid_offsets",
    "grid_points",
    "heading_rotation",
    "load_mjcf_scene",
    "load_scene",
    "matrix_to_quat",
    "occupancy_from_sdf",
    "occupancy_grid",
    "primitive_sdf",
    "primitive_sdfs",
    "quat_to_matrix",
    "save_scene",
    "scene_from_dict",
    "scene_from_mjcf",
    "scene_sdf",
    "scene_sdf_without_floor",
    "scene_to_dict",
    "scene_to_mjcf",
    "scene_worldbody_element",
    "sphere_sdf",
    "yaw_matrix",
]
