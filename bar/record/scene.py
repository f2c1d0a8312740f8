"""The robot as Foxglove's 3D panel draws it: one ``foxglove.SceneUpdate`` of every geom.

One :class:`foxglove.messages.SceneEntity` per MuJoCo body that has geoms to draw, with
``id`` and ``frame_id`` the body's tf frame name (:mod:`bar.record.frames`) and
``frame_locked`` true, so the entity follows ``/tf``. Each geom is a primitive posed in its
body (``geom_pos``/``geom_quat``), coloured by its material's or its own ``rgba``:

=========  ===============================================================================
box        CubePrimitive (size = 2 × half-sizes)
sphere     SpherePrimitive; an ellipsoid is a SpherePrimitive with three diameters
capsule    CylinderPrimitive plus a SpherePrimitive at each end
cylinder   CylinderPrimitive (MuJoCo's and Foxglove's axes are both z)
plane      a thin CubePrimitive (an infinite plane, size 0, is drawn 20 m across)
mesh       TriangleListPrimitive of the mesh's vertices and faces (``mesh_vert``/``mesh_face``)
=========  ===============================================================================

Height fields and signed-distance geoms are left out. Only the groups MuJoCo's viewer shows
by default (0, 1, 2) are drawn — robot files from mjlab and Menagerie keep their collision
geoms in group 3, under the visual meshes — unless no geom is in them; then all are.

Built and serialised with foxglove-sdk (its protobuf schema, ``foxglove.SceneUpdate``): the
``live`` extra. Written once at the start of a recording, and served to each client that
subscribes to the live view's scene channel.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bar.errors import BarError
from bar.record.frames import body_names

INSTALL_HINT = "pip install 'bar[live]'"
VISIBLE_GROUPS = (0, 1, 2)
PLANE_EXTENT = 20.0
"""Metres across an infinite plane is drawn."""
PLANE_THICKNESS = 0.001


class SceneUnavailable(BarError):
    """foxglove-sdk (the ``live`` extra) is not installed."""


def _messages() -> Any:
    try:
        import foxglove.messages as fm
    except ImportError:
        raise SceneUnavailable(f"the 3D scene needs foxglove-sdk: {INSTALL_HINT}") from None
    return fm


def scene_schema() -> tuple[str, str, bytes]:
    """(name, encoding, data) of the scene channel's schema (protobuf, foxglove-sdk's)."""
    schema = _messages().SceneUpdate.get_schema()
    return str(schema.name), str(schema.encoding), bytes(schema.data)


def drawn_geoms(model: Any) -> list[int]:
    """The geoms the scene draws (see the module's note on groups)."""
    import mujoco

    kinds = {int(t) for t in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_SPHERE,
                              mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_ELLIPSOID,
                              mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX,
                              mujoco.mjtGeom.mjGEOM_MESH)}
    shapes = [g for g in range(model.ngeom) if int(model.geom_type[g]) in kinds]
    visible = [g for g in shapes if int(model.geom_group[g]) in VISIBLE_GROUPS]
    return visible or shapes


def scene_update(model: Any, ns: int) -> Any:
    """The model's ``foxglove.messages.SceneUpdate``, stamped ``ns`` (ns since 1970)."""
    import mujoco

    fm = _messages()
    names = body_names(model)
    stamp = fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)
    per_body: dict[int, dict[str, list[Any]]] = {}
    G = mujoco.mjtGeom
    for g in drawn_geoms(model):
        prims = per_body.setdefault(int(model.geom_bodyid[g]),
                                    {"cubes": [], "spheres": [], "cylinders": [],
                                     "triangles": []})
        kind = int(model.geom_type[g])
        size = [float(s) for s in model.geom_size[g]]
        pos = model.geom_pos[g]
        quat = model.geom_quat[g]
        pose = _pose(fm, pos, quat)
        color = _colour(fm, model, g)
        if kind == G.mjGEOM_BOX:
            prims["cubes"].append(fm.CubePrimitive(
                pose=pose, size=fm.Vector3(x=2 * size[0], y=2 * size[1], z=2 * size[2]),
                color=color))
        elif kind == G.mjGEOM_PLANE:
            sx, sy = (2 * s if s > 0 else PLANE_EXTENT for s in size[:2])
            prims["cubes"].append(fm.CubePrimitive(
                pose=pose, size=fm.Vector3(x=sx, y=sy, z=PLANE_THICKNESS), color=color))
        elif kind == G.mjGEOM_SPHERE:
            d = 2 * size[0]
            prims["spheres"].append(fm.SpherePrimitive(pose=pose,
                                                       size=fm.Vector3(x=d, y=d, z=d),
                                                       color=color))
        elif kind == G.mjGEOM_ELLIPSOID:
            prims["spheres"].append(fm.SpherePrimitive(
                pose=pose, size=fm.Vector3(x=2 * size[0], y=2 * size[1], z=2 * size[2]),
                color=color))
        elif kind in (G.mjGEOM_CYLINDER, G.mjGEOM_CAPSULE):
            r, half = size[0], size[1]
            prims["cylinders"].append(fm.CylinderPrimitive(
                pose=pose, size=fm.Vector3(x=2 * r, y=2 * r, z=2 * half), bottom_scale=1.0,
                top_scale=1.0, color=color))
            if kind == G.mjGEOM_CAPSULE:  # the caps: spheres on the axis, at ±half
                axis = _rotation_z(quat) * half
                for sign in (1.0, -1.0):
                    prims["spheres"].append(fm.SpherePrimitive(
                        pose=_pose(fm, pos + sign * axis, quat),
                        size=fm.Vector3(x=2 * r, y=2 * r, z=2 * r), color=color))
        elif kind == G.mjGEOM_MESH:
            prims["triangles"].append(_mesh(fm, model, g, pose, color))
    entities = [fm.SceneEntity(timestamp=stamp, frame_id=names[b], id=names[b],
                               frame_locked=True, **prims)
                for b, prims in sorted(per_body.items())]
    return fm.SceneUpdate(entities=entities)


def _pose(fm: Any, pos: Any, quat: Any) -> Any:
    w, x, y, z = (float(v) for v in quat)
    return fm.Pose(position=fm.Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                   orientation=fm.Quaternion(x=x, y=y, z=z, w=w))


def _rotation_z(quat: Any) -> np.ndarray:
    """The geom's z axis in its body: the third column of its rotation."""
    w, x, y, z = (float(v) for v in quat)
    return np.array([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)])


def _colour(fm: Any, model: Any, g: int) -> Any:
    mat = int(model.geom_matid[g])
    r, gr, b, a = (float(v) for v in (model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]))
    return fm.Color(r=r, g=gr, b=b, a=a)


def _mesh(fm: Any, model: Any, g: int, pose: Any, color: Any) -> Any:
    """A mesh geom's triangles: its vertices (in the geom's frame, as MuJoCo keeps them)
    and its faces as indices into them."""
    m = int(model.geom_dataid[g])
    v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
    f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
    points = [fm.Point3(x=x, y=y, z=z) for x, y, z in model.mesh_vert[v0:v0 + nv].tolist()]
    indices = model.mesh_face[f0:f0 + nf].reshape(-1).tolist()
    return fm.TriangleListPrimitive(pose=pose, points=points, color=color, indices=indices)
