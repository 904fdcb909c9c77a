"""Third-party URDFs (example-robot-data: UR5, Panda) and yourdfpy's own forward kinematics, for the tests."""
from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest


def library_fk(path, base, links, cfg):
    """yourdfpy's own forward kinematics (its trimesh scene graph; meshes not loaded)."""
    import yourdfpy

    model = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    model.update_cfg(cfg)
    return [model.get_transform(frame_to=link, frame_from=base) for link in links]


def robot_data(relative: str) -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.fail("example-robot-data is not installed (pip install -e '.[test]')")
    path = Path(dist.locate_file(f"cmeel.prefix/share/example-robot-data/robots/{relative}"))
    if not path.is_file():
        pytest.fail(f"example-robot-data has no {relative}")
    return path


UR5 = "ur_description/urdf/ur5_robot.urdf"


PANDA = "panda_description/urdf/panda.urdf"
