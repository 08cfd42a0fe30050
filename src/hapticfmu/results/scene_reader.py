"""The 3D scene of a recording read back (``/tf``, ``/scene``: see :mod:`.scene`), decoded
with protobuf from the schemas in the file, and drawn with matplotlib: Foxglove's own
rendering needs a browser; this draws the same transforms and entities."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ResultsFileError


@dataclass
class SceneFrame:
    """One drawn point: each frame's pose in its parent (translation [m], quaternion x, y, z,
    w), and each entity's primitives as decoded messages."""

    time_ns: int
    transforms: dict[str, tuple[str, tuple[float, ...], tuple[float, ...]]] = field(
        default_factory=dict)
    entities: dict[str, object] = field(default_factory=dict)


def read_scene(path: str | Path) -> list[SceneFrame]:
    """Every drawn point of a recording's scene, in time order (``[]``: none drawn)."""
    from mcap.reader import make_reader

    frames: dict[int, SceneFrame] = {}
    classes: dict[int, Any] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(
                topics=["/tf", "/scene"], log_time_order=True):
            if schema is None:
                continue
            if schema.id not in classes:
                classes[schema.id] = _message_class(schema.name, schema.data, path)
            decoded = classes[schema.id].FromString(message.data)
            frame = frames.setdefault(message.log_time, SceneFrame(message.log_time))
            if channel.topic == "/tf":
                for t in decoded.transforms:
                    frame.transforms[t.child_frame_id] = (
                        t.parent_frame_id, (t.translation.x, t.translation.y, t.translation.z),
                        (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))
            else:
                frame.entities.update({e.id: e for e in decoded.entities})
    return [frames[t] for t in sorted(frames)]


def _message_class(name: str, data: bytes, path) -> Any:
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    try:
        return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    except KeyError:
        raise ResultsFileError(f"{path}: the schema of {name} does not define it") from None


def in_world(frame: SceneFrame, frame_id: str, point) -> tuple[float, float, float]:
    """``point`` of frame ``frame_id`` in the world frame, through the recorded transforms."""
    x, y, z = point
    while frame_id in frame.transforms:
        parent, t, q = frame.transforms[frame_id]
        x, y, z = _rotate(q, (x, y, z))
        x, y, z = x + t[0], y + t[1], z + t[2]
        frame_id = parent
    return (x, y, z)


def _rotate(q, v) -> tuple[float, float, float]:
    qx, qy, qz, w = q
    # v + 2 w (q x v) + 2 q x (q x v)
    cx, cy, cz = qy * v[2] - qz * v[1], qz * v[0] - qx * v[2], qx * v[1] - qy * v[0]
    ddx, ddy, ddz = qy * cz - qz * cy, qz * cx - qx * cz, qx * cy - qy * cx
    return (v[0] + 2 * (w * cx + ddx), v[1] + 2 * (w * cy + ddy), v[2] + 2 * (w * cz + ddz))


def draw_scene(frame: SceneFrame, out: Path, title: str = "") -> Path:
    """The scene at one drawn point, as a PNG: each leg a line, base and platform outlined
    through their joints, the handle and the force arrows (directions scaled as drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    legs = frame.entities.get("legs")
    if legs is not None:
        for line in legs.lines:  # type: ignore[attr-defined]
            points = [in_world(frame, legs.frame_id, (p.x, p.y, p.z))  # type: ignore[attr-defined]
                      for p in line.points]
            for k, (a, b) in enumerate(zip(points[::2], points[1::2])):
                ax.plot(*zip(a, b), color="0.35", linewidth=2.5,
                        label="legs" if k == 0 else None)
            for ends, name, color in ((points[::2], "base", "0.55"),
                                      (points[1::2], "platform", "tab:blue")):
                ring = [*ends, ends[0]]
                ax.plot(*zip(*ring), color=color, linewidth=1.5, label=name)
    if "platform" in frame.transforms:  # the handle, upright on the platform
        from .scene import HANDLE_M

        ends = [in_world(frame, "platform", (0.0, 0.0, z)) for z in (0.0, HANDLE_M)]
        ax.plot(*zip(*ends), color="tab:blue", linewidth=4, label="handle")
    _draw_arrows(ax, frame)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_box_aspect((1, 1, 0.6))
    ax.legend(loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)
    fig.savefig(out, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return out


def _draw_arrows(ax, frame: SceneFrame) -> None:
    forces = frame.entities.get("forces")
    if forces is None:
        return
    labels = iter(("hand's force (operator.F)", "wall's force (wall.F)"))
    for arrow in forces.arrows:  # type: ignore[attr-defined]
        tail = in_world(frame, forces.frame_id,  # type: ignore[attr-defined]
                        (arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z))
        length = arrow.shaft_length + arrow.head_length
        q = arrow.pose.orientation
        d = _rotate((q.x, q.y, q.z, q.w), (length, 0.0, 0.0))
        c = arrow.color
        ax.quiver(*tail, *d, color=(c.r, c.g, c.b), linewidth=2, arrow_length_ratio=0.25,
                  label=next(labels, None))
