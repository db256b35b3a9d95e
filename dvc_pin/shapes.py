"""coal shapes as plain data: what is accepted, how a shape is shipped, what it hashes to.

Three pure concerns, shared by robots (:mod:`dvc_pin.kinematics`), scenes
(:mod:`dvc_pin.scene`) and the collision check (:mod:`dvc_pin.collision`):

- **Validation** (:func:`check_shape`, :func:`check_placement`). coal takes what it is
  given: a box of size ``-1`` becomes a box of half-side ``-0.5`` and distances to it are
  meaningless (a ball inside such a link is certified free); a mesh whose vertices lie in
  a plane crashes qhull, and with it the interpreter, when its convex hull is built; a
  placement whose rotation is scaled (``SE3(100 I, 0)``) stretches every distance and
  travel bound computed through it. Every shape and placement that reaches a verdict is
  checked here first, and refused with a :class:`~dvc_pin.errors.GeometryError` that names
  it and says what is allowed.
- **Compact specs** (:func:`shape_spec`, :func:`shape_from_spec`). Pinocchio pickles a mesh
  with its bounding-volume tree (about 1 MB for a UR5 link of 600 triangles, 250 MB for the
  Panda's visual model); a spec keeps the vertices and triangles as arrays, from which the
  same tree is rebuilt deterministically. Primitives and convex polytopes travel as coal
  pickles them (exact, small).
- **Digests** (:func:`shape_digest`): a sha256 of everything about a shape that a
  distance depends on (its kind, its parameters, its vertices and faces), for the
  fingerprints that say whether two models give the same verdicts.
"""

from __future__ import annotations

import hashlib
import pickle
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from dvc_pin.errors import GeometryError

__all__ = [
    "KINDS",
    "check_placement",
    "check_shape",
    "geometry_model_from_spec",
    "geometry_model_spec",
    "geometry_objects_digest",
    "mesh_arrays",
    "placement_digest",
    "shape_digest",
    "shape_from_spec",
    "shape_kind",
    "shape_spec",
    "spans_3d",
]

# The coal shapes the package accepts, by the kind name used in messages and digests.
KINDS = ("box", "sphere", "capsule", "cylinder", "cone", "ellipsoid", "halfspace", "convex", "mesh")

_ORTHONORMAL_TOL = 1e-9  # |RᵀR - I| allowed in a placement's rotation (rounding, not scaling)
# A solid's thinnest principal extent, relative to its largest. coal's qhull (run when a
# mesh is replaced by its hull) crashes the interpreter on points flatter than about
# 3e-8 to 1e-7 of their extent (measured on random slabs); 1e-6 leaves a margin.
_SOLID_TOL = 1e-6


def shape_kind(geometry: Any) -> str:
    """The kind of a coal geometry (one of :data:`KINDS`), or ``"unsupported"``."""
    if isinstance(geometry, coal.Box):
        return "box"
    if isinstance(geometry, coal.Sphere):
        return "sphere"
    if isinstance(geometry, coal.Capsule):
        return "capsule"
    if isinstance(geometry, coal.Cylinder):
        return "cylinder"
    if isinstance(geometry, coal.Cone):
        return "cone"
    if isinstance(geometry, coal.Ellipsoid):
        return "ellipsoid"
    if isinstance(geometry, coal.Halfspace):
        return "halfspace"
    if isinstance(geometry, coal.ConvexBase):
        return "convex"
    if isinstance(geometry, coal.BVHModelBase):
        return "mesh"
    return "unsupported"


def mesh_arrays(geometry: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (N, 3), triangles (M, 3))`` of a coal BVH mesh."""
    vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
    triangles = np.empty((int(geometry.num_tris), 3), dtype=np.int64)
    for i in range(int(geometry.num_tris)):
        t = geometry.tri_indices(i)
        triangles[i] = (t[0], t[1], t[2])
    return vertices, triangles


def _convex_points(geometry: Any) -> np.ndarray:
    return np.array(geometry.points(), dtype=float).reshape(-1, 3)


def spans_3d(points: np.ndarray) -> bool:
    """True when ``points`` are not all on one plane (a solid's hull has volume).

    The smallest singular value of the centred points must exceed ``1e-6`` times the
    largest, and scipy's qhull (which raises where coal's crashes) must find a hull of
    positive volume: coplanar, collinear or coincident points, or a slab thinner than
    that, have no usable 3D convex hull (qhull fails on them, in coal's case by crashing
    the interpreter).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(pts) < 4 or not np.all(np.isfinite(pts)):
        return False
    centred = pts - pts.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    if not (sv[0] > 0.0 and sv[2] > _SOLID_TOL * sv[0]):
        return False
    from scipy.spatial import ConvexHull

    try:
        volume = ConvexHull(centred, qhull_options="Qt").volume
    except (RuntimeError, ValueError):  # scipy's QhullError is a RuntimeError
        return False
    return bool(np.isfinite(volume) and volume > 0.0)


def check_shape(geometry: Any, where: str, *, as_convex: bool = False) -> str:
    """Refuse a shape that cannot give true distances; return its kind.

    Args:
        geometry: a coal collision geometry.
        where: what it is, for the message (``"link 'link_4' of irb6600"``,
            ``"obstacle 'crate'"``).
        as_convex: the shape (a mesh) will be replaced by its convex hull, which needs
            vertices spanning 3D.

    Raises:
        GeometryError: ``None``, an unsupported kind, a non-positive or non-finite size,
            radius or length, a zero half-space normal, non-finite or too few vertices,
            a triangle index out of range, or (``as_convex``, or a convex polytope)
            points on one plane.
    """
    if geometry is None:
        raise GeometryError(f"{where} has no geometry (None); give a coal shape")
    kind = shape_kind(geometry)
    if kind == "unsupported":
        raise GeometryError(
            f"{where}: a coal {type(geometry).__name__} is not supported; use one of "
            f"{', '.join(KINDS)}"
        )

    def positive(name: str, values: Any) -> None:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
        if not (np.all(np.isfinite(arr)) and np.all(arr > 0.0)):
            raise GeometryError(
                f"{where}: the {kind}'s {name} must be positive and finite [m], got "
                f"{np.round(arr, 9).tolist()}"
            )

    if kind == "box":
        positive("half sides", geometry.halfSide)
    elif kind == "sphere":
        positive("radius", geometry.radius)
    elif kind in ("capsule", "cylinder", "cone"):
        positive("radius", geometry.radius)
        positive("half length", geometry.halfLength)
    elif kind == "ellipsoid":
        positive("radii", geometry.radii)
    elif kind == "halfspace":
        n = np.asarray(geometry.n, dtype=float)
        if not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 1e-12 and np.isfinite(geometry.d)):
            raise GeometryError(f"{where}: the half-space needs a finite non-zero normal and offset")
    elif kind == "convex":
        points = _convex_points(geometry)
        if not spans_3d(points):
            raise GeometryError(
                f"{where}: the convex polytope's {len(points)} points are not finite or lie on "
                "one plane (thinner than 1e-6 of their extent); a convex solid needs at least 4 "
                "finite points spanning 3D"
            )
    else:  # mesh
        n_vertices, n_tris = int(geometry.num_vertices), int(geometry.num_tris)
        if n_vertices < 3 or n_tris < 1:
            raise GeometryError(f"{where}: the mesh has {n_vertices} vertices and {n_tris} "
                                "triangles; it needs at least one triangle")
        vertices = np.array(geometry.vertices(), dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(vertices)):
            raise GeometryError(f"{where}: the mesh has non-finite (NaN or infinite) vertices")
        if as_convex and not spans_3d(vertices):
            raise GeometryError(
                f"{where}: the mesh's vertices lie on one plane (or a line, or a point, e.g. a "
                "zero scale; or a slab thinner than 1e-6 of its size), so it has no convex "
                "hull; use a solid mesh, or keep it as a "
                "surface (convex_hulls=False, or 'as: bvh' in a scene)"
            )
    return kind


def check_placement(placement: Any, where: str) -> pin.SE3:
    """Refuse a placement that is not a rigid motion; return it as a ``pinocchio.SE3``.

    Raises:
        GeometryError: not an ``SE3``, not finite, or a rotation that is not orthonormal
            with determinant +1 (to 1e-9): scaled, sheared or mirrored frames stretch
            every distance and travel bound computed through them.
    """
    if not isinstance(placement, pin.SE3):
        raise GeometryError(f"{where}: the placement must be a pinocchio.SE3, not "
                            f"{type(placement).__name__}")
    H = np.asarray(placement.homogeneous, dtype=float)
    if not np.all(np.isfinite(H)):
        raise GeometryError(f"{where}: the placement is not finite")
    R = H[:3, :3]
    error = float(np.abs(R.T @ R - np.eye(3)).max())
    if error > _ORTHONORMAL_TOL or np.linalg.det(R) <= 0.0:
        raise GeometryError(
            f"{where}: the placement's rotation is not a rotation (|RᵀR - I| = {error:.3g}, "
            f"det = {np.linalg.det(R):.6g}); give an orthonormal matrix with determinant +1 "
            "(e.g. pinocchio.rpy.rpyToMatrix or a normalised quaternion)"
        )
    return placement


def shape_spec(geometry: Any) -> dict[str, Any]:
    """A compact, exact description of a coal shape, for :func:`shape_from_spec`.

    A BVH mesh becomes its vertex and triangle arrays (its bounding-volume tree is
    rebuilt from them, deterministically); every other kind is coal's own pickle, which
    round-trips exactly and is small for primitives and convex polytopes.
    """
    kind = shape_kind(geometry)
    if kind == "mesh":
        vertices, triangles = mesh_arrays(geometry)
        return {"kind": "mesh", "type": type(geometry).__name__, "vertices": vertices,
                "triangles": triangles}
    return {"kind": kind, "pickle": pickle.dumps(geometry, protocol=pickle.HIGHEST_PROTOCOL)}


def shape_from_spec(spec: dict[str, Any]) -> Any:
    """The coal shape a :func:`shape_spec` describes."""
    if spec["kind"] != "mesh":
        return pickle.loads(spec["pickle"])
    cls = getattr(coal, spec["type"], coal.BVHModelOBBRSS)
    mesh = cls()
    vertices, triangles = spec["vertices"], spec["triangles"]
    mesh.beginModel(len(triangles), len(vertices))
    mesh.addVertices(np.asarray(vertices, dtype=float))
    mesh.addTriangles(np.asarray(triangles, dtype=np.int64))
    mesh.endModel()
    return mesh


def _update(h: Any, *arrays: Any) -> None:
    for a in arrays:
        arr = np.ascontiguousarray(np.asarray(a, dtype=float))
        h.update(str(arr.shape).encode())
        h.update(arr.astype("<f8").tobytes())


def shape_digest(geometry: Any) -> bytes:
    """sha256 of a shape's kind and of every number a distance to it depends on."""
    kind = shape_kind(geometry)
    h = hashlib.sha256(kind.encode())
    if kind == "box":
        _update(h, geometry.halfSide)
    elif kind == "sphere":
        _update(h, geometry.radius)
    elif kind in ("capsule", "cylinder", "cone"):
        _update(h, geometry.radius, geometry.halfLength)
    elif kind == "ellipsoid":
        _update(h, geometry.radii)
    elif kind == "halfspace":
        _update(h, geometry.n, geometry.d)
    elif kind == "convex":
        _update(h, _convex_points(geometry), geometry.num_polygons)
    elif kind == "mesh":
        vertices, triangles = mesh_arrays(geometry)
        _update(h, vertices, triangles)
    else:
        h.update(type(geometry).__name__.encode())
    _update(h, getattr(geometry, "getSweptSphereRadius", lambda: 0.0)())
    return h.digest()


def placement_digest(placement: pin.SE3) -> bytes:
    """sha256 of a placement's homogeneous matrix (little-endian float64)."""
    h = hashlib.sha256()
    _update(h, placement.homogeneous)
    return h.digest()


# ------------------------------------------------------------- geometry models
def geometry_model_spec(geometry_model: pin.GeometryModel) -> list[dict[str, Any]]:
    """A compact, exact description of a Pinocchio ``GeometryModel`` (see :func:`shape_spec`).

    Each object keeps its name, parent joint and frame, placement, shape and the mesh
    attributes a viewer reads (path, scale, colour, material override).
    """
    out = []
    for g in geometry_model.geometryObjects:
        out.append({
            "name": g.name,
            "parent_joint": int(g.parentJoint),
            "parent_frame": int(g.parentFrame),
            "placement": np.array(g.placement.homogeneous, dtype=float),
            "shape": shape_spec(g.geometry),
            "mesh_path": str(g.meshPath),
            "mesh_scale": np.array(g.meshScale, dtype=float),
            "mesh_color": np.array(g.meshColor, dtype=float),
            "override_material": bool(g.overrideMaterial),
        })
    return out


def geometry_model_from_spec(spec: list[dict[str, Any]]) -> pin.GeometryModel:
    """The ``GeometryModel`` a :func:`geometry_model_spec` describes."""
    model = pin.GeometryModel()
    for item in spec:
        placement = pin.SE3(item["placement"])
        g = pin.GeometryObject(
            item["name"], item["parent_joint"], item["parent_frame"], placement,
            shape_from_spec(item["shape"]), item["mesh_path"], item["mesh_scale"],
            item["override_material"], item["mesh_color"],
        )
        model.addGeometryObject(g)
    return model


def geometry_objects_digest(h: Any, objects: Any) -> None:
    """Feed ``h`` (a hashlib object) with every verdict-relevant number of ``objects``.

    Names, parent joints, parent frames, placements and shapes, in order (mesh paths,
    scales and colours do not matter: the shape's vertices are hashed as loaded).
    """
    for g in objects:
        h.update(str(g.name).encode())
        h.update(f"{int(g.parentJoint)}/{int(g.parentFrame)}".encode())
        h.update(placement_digest(g.placement))
        h.update(shape_digest(g.geometry))
