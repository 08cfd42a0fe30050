"""The device as a 3D scene, for Foxglove's 3D panel: frame transforms on ``/tf`` and the
scene's entities on ``/scene`` (the SDK's ``foxglove.messages``), drawn in the recording
process from the rows it records, at most ``SCENE_HZ`` times a second of simulated time (a
viewer needs no more; every point is still on the signal channels).

The 6-DOF device: the base and its six joints, the platform and the handle on it (frame
``platform``, from the pose ``plant.x_x .. x_rz``), the six legs from base joint to platform
joint, and the hand's and the wall's forces as arrows at the handle. The 1-DOF device: the
handle (frame ``handle``, at ``plant.x`` along x), the wall at ``wall.x_w`` and the same two
forces. No numpy: this process starts while the loop runs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from hapticfmu.models.stewart_layout import Geometry, joint_coordinates

SCENE_HZ = 60.0  # the default; ``hapticfmu run --scene-rate``
STATIC_EVERY_NS = 1_000_000_000  # the parts that never move, sent again after this
WORLD = "world"
ARROW_M_PER_N = 0.02  # an arrow's length per newton of force
HANDLE_M = 0.06  # the handle's height above the platform

_GREY, _STEEL, _BLUE = (0.55, 0.55, 0.6, 1.0), (0.75, 0.78, 0.82, 1.0), (0.2, 0.45, 0.9, 1.0)
_HAND, _WALL = (0.95, 0.55, 0.1, 1.0), (0.85, 0.15, 0.15, 1.0)
_COLORS = {c: Color(r=c[0], g=c[1], b=c[2], a=c[3]) for c in (_GREY, _STEEL, _BLUE, _HAND, _WALL)}


def rotation(rx: float, ry: float, rz: float) -> list[list[float]]:
    """R = Rz(rz) Ry(ry) Rx(rx), as the plant's own kinematics (hapticfmu.models.stewart)."""
    ca, sa, cb, sb, cg, sg = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    return [[cb * cg, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa],
            [cb * sg, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa],
            [-sb, cb * sa, cb * ca]]


def quaternion(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the same rotation: qz * qy * qx."""
    cx, sx = math.cos(rx / 2), math.sin(rx / 2)
    cy, sy = math.cos(ry / 2), math.sin(ry / 2)
    cz, sz = math.cos(rz / 2), math.sin(rz / 2)
    return (cz * cy * sx - sz * sy * cx, cz * sy * cx + sz * cy * sx,
            sz * cy * cx - cz * sy * sx, cz * cy * cx + sz * sy * sx)


def legs(geometry: Geometry, pose: Sequence[float],
         joints=None) -> list[tuple[tuple[float, ...], ...]]:
    """Each leg's (base joint, platform joint) in the base frame at ``pose`` (x, y, z [m],
    rx, ry, rz [rad]) from the home pose; ``joints``: ``joint_coordinates(geometry)``."""
    base, anchors = joints or joint_coordinates(geometry)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation(*pose[3:6])
    ox, oy, oz = pose[0], pose[1], geometry.home_height + pose[2]
    return [(b, (ox + r00 * ax + r01 * ay + r02 * az, oy + r10 * ax + r11 * ay + r12 * az,
                 oz + r20 * ax + r21 * ay + r22 * az)) for b, (ax, ay, az) in zip(base, anchors)]


def _toward(direction: Sequence[float]) -> tuple[float, float, float, float]:
    """The rotation taking +x to ``direction`` (an arrow's orientation), (x, y, z, w)."""
    n = math.sqrt(sum(d * d for d in direction)) or 1.0
    ux, uy, uz = (d / n for d in direction)
    w = 1.0 + ux  # half-way quaternion between (1, 0, 0) and u
    if w < 1e-9:
        return (0.0, 0.0, 1.0, 0.0)  # opposite: half a turn about z
    x, y, z = 0.0, -uz, uy
    norm = math.sqrt(w * w + y * y + z * z)
    return (x / norm, y / norm, z / norm, w / norm)


class Scene:
    """Draws the device at a row's values: ``draw(row, time_ns)``, every ``period_ns``.

    ``columns``: where each signal it reads is in a row ("plant.x_x" -> index).
    """

    def __init__(self, context, columns: dict[str, int], parameters: dict[str, str],
                 six_dof: bool, hz: float = SCENE_HZ) -> None:

        self.columns, self.six_dof = columns, six_dof
        self.period_ns = round(1e9 / hz)
        self.next_ns = -(1 << 62)
        self._tf = FrameTransformsChannel("/tf", context=context)
        self._scene = SceneUpdateChannel("/scene", context=context)
        number = lambda name, default: float(parameters.get(name) or default)  # noqa: E731
        self.geometry = Geometry(number("plant.base_radius", 0.15),
                                 number("plant.platform_radius", 0.10),
                                 number("plant.base_half_angle", 0.174533),
                                 number("plant.platform_half_angle", 0.174533),
                                 number("plant.home_height", 0.10))
        self.wall_x = number("wall.x_w", 0.0)
        self._joints = joint_coordinates(self.geometry)
        self._static_ns = -(1 << 62)  # when the parts that never move were last sent
        self._forces_found: list | None = None

    def draw(self, value: Callable[[str], float], time_ns: int) -> None:
        """The scene at one point; ``value(name)`` reads a signal of the row."""
        self.next_ns = time_ns + self.period_ns
        if self.six_dof:
            self._draw_six(value, time_ns)
        else:
            self._draw_one(value, time_ns)

    def _draw_six(self, value, time_ns: int) -> None:

        pose = [value(f"plant.x_{a}") for a in ("x", "y", "z", "rx", "ry", "rz")]
        g = self.geometry
        self._transforms(time_ns, ("base", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
                         ("platform", (pose[0], pose[1], g.home_height + pose[2]),
                          quaternion(*pose[3:6])), parent_of={"platform": "base"})
        points = [Point3(x=p[0], y=p[1], z=p[2]) for leg in legs(g, pose, self._joints)
                  for p in leg]
        entities = self._static(time_ns, lambda: [
            _entity("base", "base", time_ns, cylinders=[_disc(g.base_radius, _GREY)]),
            _entity("platform", "platform", time_ns,
                    cylinders=[_disc(g.platform_radius, _STEEL),
                               _rod((0.0, 0.0, HANDLE_M / 2), HANDLE_M, 0.012, _BLUE)])])
        entities += [
            SceneEntity(timestamp=_stamp(time_ns), frame_id="base", id="legs", lines=[
                LinePrimitive(type=LinePrimitiveLineType.LineList, thickness=0.008,
                              points=points, color=_COLORS[_STEEL])]),
            self._forces("base", self._handle_in_base(pose), time_ns, value, ("x", "y", "z"))]
        self._scene.log(SceneUpdate(entities=entities), log_time=time_ns)

    def _static(self, time_ns: int, parts) -> list:
        """The parts that never move in their frames, once a second of simulated time (a
        viewer that seeks into the file finds them soon), else none."""
        if time_ns < self._static_ns + STATIC_EVERY_NS:
            return []
        self._static_ns = time_ns
        return parts()

    def _draw_one(self, value, time_ns: int) -> None:

        x = value("plant.x")
        self._transforms(time_ns, ("handle", (x, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
        entities = self._static(time_ns, lambda: [
            _entity("wall", WORLD, time_ns, cubes=[CubePrimitive(
                pose=Pose(position=_vector((self.wall_x + 0.002, 0.0, 0.0)),
                          orientation=_quaternion((0.0, 0.0, 0.0, 1.0))),
                size=Vector3(x=0.004, y=0.08, z=0.08), color=_color(_WALL))]),
            _entity("handle", "handle", time_ns,
                    cylinders=[_rod((0.0, 0.0, 0.0), 0.05, 0.012, _BLUE)])])
        entities.append(self._forces("handle", (0.0, 0.0, 0.0), time_ns, value, ()))
        self._scene.log(SceneUpdate(entities=entities), log_time=time_ns)

    def _transforms(self, time_ns: int, *frames, parent_of: dict | None = None) -> None:

        self._tf.log(FrameTransforms(transforms=[
            FrameTransform(timestamp=_stamp(time_ns),
                           parent_frame_id=(parent_of or {}).get(child, WORLD),
                           child_frame_id=child, translation=Vector3(x=t[0], y=t[1], z=t[2]),
                           rotation=_quaternion(q)) for child, t, q in frames]),
            log_time=time_ns)

    def _forces(self, frame: str, at, time_ns: int, value, axes: tuple[str, ...]):
        """The hand's force and the wall's as arrows from ``at`` in ``frame``."""

        arrows = []
        for names, color in self._force_names(axes):
            force = [value(n) for n in names] + [0.0] * (3 - len(names))
            length = math.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2) * ARROW_M_PER_N
            if length > 0.0:
                arrows.append(ArrowPrimitive(
                    pose=Pose(position=_vector(at), orientation=_quaternion(_toward(force))),
                    shaft_length=0.8 * length, shaft_diameter=0.006, head_length=0.2 * length,
                    head_diameter=0.014, color=_COLORS[color]))
        return _entity("forces", frame, time_ns, arrows=arrows)

    def _force_names(self, axes: tuple[str, ...]) -> list[tuple[list[str], tuple]]:
        """The recorded forces' signals, and their arrows' colours (found once)."""
        if self._forces_found is None:
            self._forces_found = []
            for name, color in (("operator.F", _HAND), ("wall.F", _WALL)):
                names = [f"{name}_{a}" for a in axes] if axes else [name]
                if all(n in self.columns for n in names):
                    self._forces_found.append((names, color))
        return self._forces_found

    def _handle_in_base(self, pose: Sequence[float]) -> tuple[float, float, float]:
        """The handle's tip, in the base frame."""
        R = rotation(*pose[3:6])
        return (pose[0] + R[0][2] * HANDLE_M, pose[1] + R[1][2] * HANDLE_M,
                self.geometry.home_height + pose[2] + R[2][2] * HANDLE_M)


def _entity(id: str, frame: str, time_ns: int, arrows=(), cylinders=(), cubes=()):

    return SceneEntity(timestamp=_stamp(time_ns), frame_id=frame, id=id, arrows=list(arrows),
                       cylinders=list(cylinders), cubes=list(cubes))


def _update(entities):

    return SceneUpdate(entities=entities)


def _disc(radius: float, color):

    return CylinderPrimitive(pose=Pose(position=_vector((0.0, 0.0, 0.0)),
                                       orientation=_quaternion((0.0, 0.0, 0.0, 1.0))),
                             size=Vector3(x=2 * radius, y=2 * radius, z=0.006),
                             color=_color(color))


def _rod(centre, length: float, diameter: float, color):

    return CylinderPrimitive(pose=Pose(position=_vector(centre),
                                       orientation=_quaternion((0.0, 0.0, 0.0, 1.0))),
                             size=Vector3(x=diameter, y=diameter, z=length), color=_color(color))


def _point(p):

    return Point3(x=p[0], y=p[1], z=p[2])


def _vector(p):

    return Vector3(x=p[0], y=p[1], z=p[2])


def _quaternion(q):

    return Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])


def _color(c):

    return Color(r=c[0], g=c[1], b=c[2], a=c[3])


def _stamp(time_ns: int):

    return Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)


# The components a scene reads, found by their FMU's model (a scenario names them freely)
_ROLES = {"HapticPlant6": ("plant", True), "HapticPlant": ("plant", False),
          "HapticOperator6": ("operator", True), "HapticOperator": ("operator", False),
          "HapticWall6": ("wall", True), "HapticWall": ("wall", False)}


def scene_for(header: dict, context) -> Scene | None:
    """The scene of a recording process's header (None: no device pose recorded, or
    ``scene_hz`` 0): its plant, operator and wall found by their models."""
    hz = float(header.get("scene_hz", 0.0))
    columns: dict[str, int] = {}
    renamed: dict[str, str] = {}
    six_dof = None
    for ch in header["channels"]:
        role = _ROLES.get(ch["schema_name"].removeprefix("hapticfmu."))
        if role is None:
            continue
        name, component = role[0], ch["topic"].lstrip("/")
        if name == "plant":
            six_dof = role[1]
        renamed[component] = name
        columns.update({f"{name}.{f['name']}": 1 + f["index"] for f in ch["fields"]})
    pose = [f"plant.x_{a}" for a in ("x", "y", "z", "rx", "ry", "rz")] if six_dof else ["plant.x"]
    if hz <= 0.0 or six_dof is None or not all(p in columns for p in pose):
        return None
    parameters = {}
    for key, value in header["metadata"].get("hapticfmu.parameters", {}).items():
        component, _, parameter = key.partition(".")
        if component in renamed:
            parameters[f"{renamed[component]}.{parameter}"] = value
    return Scene(context, columns, parameters, six_dof, hz)
