"""The planner's vocabulary as Python types, mirroring `arbornav_core` (same names, same fields, same units).

Every type is a frozen, keyword-only dataclass that checks its fields when it is built: a wrong type is a
`TypeError` and a bad value a `ValueError`, both naming the field (`PerceivedObject.size_m: ...`).
Points are tuples: `Vec2 = (x, y)`, `Vec3 = (x, y, z)`, metres, world frame (x east, y north, z up).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal, TypeAlias, TypeVar

Vec2: TypeAlias = tuple[float, float]
Vec3: TypeAlias = tuple[float, float, float]

_E = TypeVar("_E", bound=StrEnum)
_T = TypeVar("_T")


class ObjectKind(StrEnum):
    """What an object is, as far as planning cares."""

    BOX = "box"
    """A box that may be pushed and climbed."""
    PLATFORM = "platform"
    """The goal platform."""
    WALL = "wall"
    """A fixed wall: never movable, never climbable."""


class Movability(StrEnum):
    """What the robot knows about whether an object can be pushed (learned by pushing)."""

    UNKNOWN = "unknown"
    MOVABLE = "movable"
    IMMOVABLE = "immovable"


class Side(StrEnum):
    """A side of an object."""

    NORTH = "north"
    SOUTH = "south"
    EAST = "east"
    WEST = "west"


class SkillKind(StrEnum):
    """The skills of the library."""

    WALK_TO = "walk_to"
    PUSH_TO = "push_to"
    CLIMB_ONTO = "climb_onto"


class FailureReason(StrEnum):
    """Why a primitive failed."""

    IMMOVABLE = "immovable"
    UNREACHABLE = "unreachable"
    TOO_HIGH = "too_high"
    BLOCKED = "blocked"
    OUTSIDE_AREA = "outside_area"
    UNKNOWN_OBJECT = "unknown_object"
    INVALID_TARGET = "invalid_target"
    NOT_BESIDE = "not_beside"
    NO_ROOM = "no_room"
    WRONG_LEVEL = "wrong_level"
    STUCK = "stuck"
    FELL = "fell"
    TIMEOUT = "timeout"


# ---- field checks: each names the field it checks -------------------------------------------------------


def _number(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name}: expected a number, got {type(value).__name__}")
    f = float(value)
    if not math.isfinite(f):
        raise ValueError(f"{name}: expected a finite number, got {value}")
    return f


def _count(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name}: expected an int, got {type(value).__name__}")
    if value < 0 or value > 2**32 - 1:
        raise ValueError(f"{name}: expected an int within 0..=4294967295, got {value}")
    return value


def _text(value: object, name: str) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected a str, got {type(value).__name__}")
    return value


def _flag(value: object, name: str) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"{name}: expected a bool, got {type(value).__name__}")
    return value


def _vec(value: object, n: int, name: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TypeError(f"{name}: expected a sequence of {n} numbers, got {type(value).__name__}")
    if len(value) != n:
        raise ValueError(f"{name}: expected {n} numbers, got {len(value)}")
    return tuple(_number(v, f"{name}[{i}]") for i, v in enumerate(value))


def _vec2(value: object, name: str) -> Vec2:
    x, y = _vec(value, 2, name)
    return (x, y)


def _vec3(value: object, name: str) -> Vec3:
    x, y, z = _vec(value, 3, name)
    return (x, y, z)


def _enum(value: object, cls: type[_E], name: str) -> _E:
    if isinstance(value, cls):
        return value
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected an arbornav.{cls.__name__}, got {type(value).__name__}")
    try:
        return cls(value)
    except ValueError:
        allowed = ", ".join(m.value for m in cls)
        raise ValueError(f"{name}: unknown {cls.__name__} {value!r} (one of {allowed})") from None


def _instance(value: object, cls: type[_T], name: str) -> _T:
    if not isinstance(value, cls):
        raise TypeError(f"{name}: expected an arbornav.{cls.__name__}, got {type(value).__name__}")
    return value


def _items(value: object, cls: type[_T], name: str) -> tuple[_T, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TypeError(f"{name}: expected a sequence of arbornav.{cls.__name__}, got {type(value).__name__}")
    return tuple(_instance(v, cls, f"{name}[{i}]") for i, v in enumerate(value))


def _names(value: object, name: str) -> tuple[str, ...]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise TypeError(f"{name}: expected a sequence of str, got {type(value).__name__}")
    return tuple(_text(v, f"{name}[{i}]") for i, v in enumerate(value))


def _set(obj: object, attr: str, value: object) -> None:
    object.__setattr__(obj, attr, value)


def _trusted(cls: type[_T], **fields: Any) -> _T:
    """An instance built from values the Rust side produced (already valid): no checks, no copies."""
    obj = object.__new__(cls)
    for k, v in fields.items():
        object.__setattr__(obj, k, v)
    return obj


def _xy(v: Vec2) -> dict[str, float]:
    return {"x": v[0], "y": v[1]}


def _xyz(v: Vec3) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _from_xy(d: Mapping[str, Any]) -> Vec2:
    return (float(d["x"]), float(d["y"]))


def _from_xyz(d: Mapping[str, Any]) -> Vec3:
    return (float(d["x"]), float(d["y"]), float(d["z"]))


# ---- the vocabulary --------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True, slots=True)
class Rect:
    """An axis-aligned rectangle in the ground plane, metres."""

    min: Vec2
    max: Vec2

    def __post_init__(self) -> None:
        _set(self, "min", _vec2(self.min, "Rect.min"))
        _set(self, "max", _vec2(self.max, "Rect.max"))
        if self.min[0] > self.max[0] or self.min[1] > self.max[1]:
            raise ValueError(f"Rect: min {self.min} is not below max {self.max}")

    @staticmethod
    def from_center(center: Vec2, size_x: float, size_y: float) -> Rect:
        cx, cy = _vec2(center, "Rect.from_center(center)")
        hx = _number(size_x, "Rect.from_center(size_x)") / 2
        hy = _number(size_y, "Rect.from_center(size_y)") / 2
        return Rect(min=(cx - hx, cy - hy), max=(cx + hx, cy + hy))

    def _to_native(self) -> dict[str, Any]:
        return {"min": _xy(self.min), "max": _xy(self.max)}

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> Rect:
        return Rect(min=_from_xy(d["min"]), max=_from_xy(d["max"]))


@dataclass(frozen=True, kw_only=True, slots=True)
class RobotSpec:
    """The robot's body and skill limits (defaults: the paper's quadruped, `RobotSpec::default()`)."""

    length_m: float = 0.70
    width_m: float = 0.31
    height_m: float = 0.40
    max_climb_m: float = 0.25
    sensing_range_m: float = 6.0
    fov_deg: float = 120.0
    walk_speed_m_s: float = 0.8
    push_speed_m_s: float = 0.3
    reach_m: float = 0.6

    def __post_init__(self) -> None:
        for name in _ROBOT_FIELDS:
            value = _number(getattr(self, name), f"RobotSpec.{name}")
            if value <= 0:
                raise ValueError(f"RobotSpec.{name}: expected a positive number, got {value}")
            _set(self, name, value)

    def _to_native(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in _ROBOT_FIELDS}

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> RobotSpec:
        return RobotSpec(**{name: float(d[name]) for name in _ROBOT_FIELDS})


_ROBOT_FIELDS = (
    "length_m",
    "width_m",
    "height_m",
    "max_climb_m",
    "sensing_range_m",
    "fov_deg",
    "walk_speed_m_s",
    "push_speed_m_s",
    "reach_m",
)


@dataclass(frozen=True, kw_only=True, slots=True)
class TaskSpec:
    """The static task: what to reach, where the robot may go, the robot, the primitive budget."""

    name: str
    instruction: str
    goal_object: str
    """The id of the object to stand on."""
    bounds: Rect
    """Bounding box of the feasible area."""
    area: Sequence[Vec2]
    """The feasible area, a polygon (at least 3 vertices)."""
    robot: RobotSpec = field(default_factory=RobotSpec)
    max_primitives: int = 10

    def __post_init__(self) -> None:
        _text(self.name, "TaskSpec.name")
        _text(self.instruction, "TaskSpec.instruction")
        if not _text(self.goal_object, "TaskSpec.goal_object"):
            raise ValueError("TaskSpec.goal_object: empty")
        _instance(self.bounds, Rect, "TaskSpec.bounds")
        if isinstance(self.area, (str, bytes)) or not isinstance(self.area, Sequence):
            raise TypeError(f"TaskSpec.area: expected a sequence of (x, y), got {type(self.area).__name__}")
        area = tuple(_vec2(v, f"TaskSpec.area[{i}]") for i, v in enumerate(self.area))
        if len(area) < 3:
            raise ValueError(f"TaskSpec.area: a polygon needs at least 3 vertices, got {len(area)}")
        _set(self, "area", area)
        _instance(self.robot, RobotSpec, "TaskSpec.robot")
        if _count(self.max_primitives, "TaskSpec.max_primitives") == 0:
            raise ValueError("TaskSpec.max_primitives: must be at least 1")

    def _to_native(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "instruction": self.instruction,
            "goal_object": self.goal_object,
            "bounds": self.bounds._to_native(),
            "area": [_xy(v) for v in self.area],
            "robot": self.robot._to_native(),
            "max_primitives": self.max_primitives,
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> TaskSpec:
        return TaskSpec(
            name=d["name"],
            instruction=d["instruction"],
            goal_object=d["goal_object"],
            bounds=Rect._from_native(d["bounds"]),
            area=[_from_xy(v) for v in d["area"]],
            robot=RobotSpec._from_native(d["robot"]),
            max_primitives=d["max_primitives"],
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class RobotState:
    """Where the robot is: footprint centre (x, y) and the height of the surface it stands on (z)."""

    position_m: Vec3
    yaw_rad: float = 0.0
    """Heading, radians, counter-clockwise from +x."""
    standing_on: str | None = None
    """The object the robot stands on, None on the ground."""

    def __post_init__(self) -> None:
        _set(self, "position_m", _vec3(self.position_m, "RobotState.position_m"))
        _set(self, "yaw_rad", _number(self.yaw_rad, "RobotState.yaw_rad"))
        if self.standing_on is not None:
            _text(self.standing_on, "RobotState.standing_on")

    def _to_native(self) -> dict[str, Any]:
        return {"position_m": _xyz(self.position_m), "yaw_rad": self.yaw_rad, "standing_on": self.standing_on}

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> RobotState:
        return _trusted(
            RobotState,
            position_m=_from_xyz(d["position_m"]),
            yaw_rad=float(d["yaw_rad"]),
            standing_on=d.get("standing_on"),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class PerceivedObject:
    """An object the robot has seen, with its estimated geometry."""

    id: str
    kind: ObjectKind
    size_m: Vec3
    """Extents along x, y, z."""
    position_m: Vec3
    """Centre of the footprint (x, y) and the base height (z)."""
    colour: str = "grey"
    size_sigma_m: float = 0.0
    """Standard deviation of the size estimate."""
    position_sigma_m: float = 0.0
    movable: Movability = Movability.UNKNOWN
    visible: bool = True
    """Whether it is in view now (else remembered)."""
    last_seen_step: int = 0

    def __post_init__(self) -> None:
        if not _text(self.id, "PerceivedObject.id"):
            raise ValueError("PerceivedObject.id: empty")
        _set(self, "kind", _enum(self.kind, ObjectKind, "PerceivedObject.kind"))
        size = _vec3(self.size_m, "PerceivedObject.size_m")
        if min(size) <= 0:
            raise ValueError(f"PerceivedObject.size_m: extents must be positive, got {size}")
        _set(self, "size_m", size)
        _set(self, "position_m", _vec3(self.position_m, "PerceivedObject.position_m"))
        _text(self.colour, "PerceivedObject.colour")
        for name in ("size_sigma_m", "position_sigma_m"):
            value = _number(getattr(self, name), f"PerceivedObject.{name}")
            if value < 0:
                raise ValueError(f"PerceivedObject.{name}: must not be negative, got {value}")
            _set(self, name, value)
        _set(self, "movable", _enum(self.movable, Movability, "PerceivedObject.movable"))
        _flag(self.visible, "PerceivedObject.visible")
        _count(self.last_seen_step, "PerceivedObject.last_seen_step")

    def _to_native(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind.value,
            "colour": self.colour,
            "size_m": _xyz(self.size_m),
            "position_m": _xyz(self.position_m),
            "size_sigma_m": self.size_sigma_m,
            "position_sigma_m": self.position_sigma_m,
            "movable": self.movable.value,
            "visible": self.visible,
            "last_seen_step": self.last_seen_step,
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> PerceivedObject:
        return _trusted(
            PerceivedObject,
            id=d["id"],
            kind=ObjectKind(d["kind"]),
            colour=d["colour"],
            size_m=_from_xyz(d["size_m"]),
            position_m=_from_xyz(d["position_m"]),
            size_sigma_m=float(d["size_sigma_m"]),
            position_sigma_m=float(d.get("position_sigma_m", 0.0)),
            movable=Movability(d["movable"]),
            visible=d["visible"],
            last_seen_step=d["last_seen_step"],
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class Observation:
    """An egocentric observation: the robot's state and every object seen so far (its memory)."""

    step: int
    """Primitives executed so far."""
    time_s: float
    """Simulated time, seconds."""
    robot: RobotState
    objects: Sequence[PerceivedObject] = ()
    new_objects: Sequence[str] = ()
    """Ids first seen in this observation."""
    revised_objects: Sequence[str] = ()
    """Ids whose estimate changed noticeably."""
    seen_on_the_way: Sequence[Mapping[str, Any]] = ()
    """The poses the robot looked from on its way since the previous observation, as the simulator gives
    them (``{"position_m": {"x", "y", "z"}, "yaw_rad"}``); empty for a world that sees only where a
    primitive ends."""

    def __post_init__(self) -> None:
        _count(self.step, "Observation.step")
        _set(self, "time_s", _number(self.time_s, "Observation.time_s"))
        _instance(self.robot, RobotState, "Observation.robot")
        _set(self, "objects", _items(self.objects, PerceivedObject, "Observation.objects"))
        _set(self, "new_objects", _names(self.new_objects, "Observation.new_objects"))
        _set(self, "revised_objects", _names(self.revised_objects, "Observation.revised_objects"))
        _set(self, "seen_on_the_way", tuple(self.seen_on_the_way))

    def object(self, id: str) -> PerceivedObject | None:
        """The object of this id, if seen."""
        return next((o for o in self.objects if o.id == id), None)

    def _to_native(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "time_s": self.time_s,
            "robot": self.robot._to_native(),
            "objects": [o._to_native() for o in self.objects],
            "new_objects": list(self.new_objects),
            "revised_objects": list(self.revised_objects),
            "seen_on_the_way": list(self.seen_on_the_way),
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> Observation:
        return _trusted(
            Observation,
            step=d["step"],
            time_s=float(d["time_s"]),
            robot=RobotState._from_native(d["robot"]),
            objects=tuple(PerceivedObject._from_native(o) for o in d["objects"]),
            new_objects=tuple(d["new_objects"]),
            revised_objects=tuple(d["revised_objects"]),
            seen_on_the_way=tuple(d.get("seen_on_the_way", ())),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class Target:
    """Where a primitive should go: a metric point (`Target.point(x, y)`) or beside a side of an object
    (`Target.beside("crate", Side.WEST)`)."""

    type: Literal["point", "beside"]
    x: float | None = None
    y: float | None = None
    object: str | None = None
    side: Side | None = None

    def __post_init__(self) -> None:
        if self.type == "point":
            _set(self, "x", _number(self.x, "Target.x"))
            _set(self, "y", _number(self.y, "Target.y"))
            if self.object is not None or self.side is not None:
                raise ValueError("Target: a point target has no object or side")
        elif self.type == "beside":
            if not _text(self.object, "Target.object"):
                raise ValueError("Target.object: empty")
            _set(self, "side", _enum(self.side, Side, "Target.side"))
            if self.x is not None or self.y is not None:
                raise ValueError("Target: a beside target has no x or y")
        else:
            raise ValueError(f"Target.type: expected 'point' or 'beside', got {self.type!r}")

    @staticmethod
    def point(x: float, y: float) -> Target:
        return Target(type="point", x=x, y=y)

    @staticmethod
    def beside(object: str, side: Side | str) -> Target:
        return Target(type="beside", object=object, side=_enum(side, Side, "Target.side"))

    def __str__(self) -> str:
        if self.type == "point":
            return f"({self.x:.2f}, {self.y:.2f})"
        return f"beside {self.object} ({self.side} side)"

    def _to_native(self) -> dict[str, Any]:
        if self.type == "point":
            return {"type": "point", "x": self.x, "y": self.y}
        assert self.side is not None
        return {"type": "beside", "object": self.object, "side": self.side.value}

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> Target:
        if d["type"] == "point":
            return Target.point(float(d["x"]), float(d["y"]))
        return Target.beside(d["object"], d["side"])


@dataclass(frozen=True, kw_only=True, slots=True)
class Primitive:
    """One primitive skill with its parameters: `Primitive.walk_to(target)`, `Primitive.push_to(object,
    target)`, `Primitive.climb_onto(object)`."""

    skill: SkillKind
    object: str | None = None
    """The pushed or climbed object (push_to, climb_onto)."""
    target: Target | None = None
    """Where to walk or push to (walk_to, push_to)."""

    def __post_init__(self) -> None:
        skill = _enum(self.skill, SkillKind, "Primitive.skill")
        _set(self, "skill", skill)
        needs_object = skill in (SkillKind.PUSH_TO, SkillKind.CLIMB_ONTO)
        needs_target = skill in (SkillKind.WALK_TO, SkillKind.PUSH_TO)
        if needs_object:
            if not _text(self.object, "Primitive.object"):
                raise ValueError("Primitive.object: empty")
        elif self.object is not None:
            raise ValueError(f"Primitive.object: {skill} takes no object")
        if needs_target:
            _instance(self.target, Target, "Primitive.target")
        elif self.target is not None:
            raise ValueError(f"Primitive.target: {skill} takes no target")

    @staticmethod
    def walk_to(target: Target) -> Primitive:
        return Primitive(skill=SkillKind.WALK_TO, target=target)

    @staticmethod
    def push_to(object: str, target: Target) -> Primitive:
        return Primitive(skill=SkillKind.PUSH_TO, object=object, target=target)

    @staticmethod
    def climb_onto(object: str) -> Primitive:
        return Primitive(skill=SkillKind.CLIMB_ONTO, object=object)

    def __str__(self) -> str:
        if self.skill == SkillKind.WALK_TO:
            return f"walk_to {self.target}"
        if self.skill == SkillKind.PUSH_TO:
            return f"push_to {self.object} -> {self.target}"
        return f"climb_onto {self.object}"

    def _to_native(self) -> dict[str, Any]:
        d: dict[str, Any] = {"skill": self.skill.value}
        if self.object is not None:
            d["object"] = self.object
        if self.target is not None:
            d["target"] = self.target._to_native()
        return d

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> Primitive:
        target = d.get("target")
        return Primitive(
            skill=SkillKind(d["skill"]),
            object=d.get("object"),
            target=None if target is None else Target._from_native(target),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class SkillOutcome:
    """What executing a primitive did: `SkillOutcome.succeeded(...)` or `SkillOutcome.failed(reason, ...)`."""

    failure: FailureReason | None = None
    """None on success."""
    detail: str = ""
    duration_s: float = 0.0
    """Simulated time the attempt took."""

    def __post_init__(self) -> None:
        if self.failure is not None:
            _set(self, "failure", _enum(self.failure, FailureReason, "SkillOutcome.failure"))
        _text(self.detail, "SkillOutcome.detail")
        duration = _number(self.duration_s, "SkillOutcome.duration_s")
        if duration < 0:
            raise ValueError(f"SkillOutcome.duration_s: must not be negative, got {duration}")
        _set(self, "duration_s", duration)

    @property
    def ok(self) -> bool:
        return self.failure is None

    @staticmethod
    def succeeded(detail: str = "", duration_s: float = 0.0) -> SkillOutcome:
        return SkillOutcome(detail=detail, duration_s=duration_s)

    @staticmethod
    def failed(reason: FailureReason | str, detail: str = "", duration_s: float = 0.0) -> SkillOutcome:
        return SkillOutcome(
            failure=_enum(reason, FailureReason, "SkillOutcome.failure"), detail=detail, duration_s=duration_s
        )

    def _to_native(self) -> dict[str, Any]:
        return {
            "failure": None if self.failure is None else self.failure.value,
            "detail": self.detail,
            "duration_s": self.duration_s,
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> SkillOutcome:
        f = d.get("failure")
        return _trusted(
            SkillOutcome,
            failure=None if f is None else FailureReason(f),
            detail=d["detail"],
            duration_s=float(d["duration_s"]),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class BodySnapshot:
    """A body of the world in ground truth, for visualisation."""

    id: str
    kind: ObjectKind
    size_m: Vec3
    center_m: Vec3
    """Centre of the body (not of its footprint)."""
    yaw_rad: float = 0.0
    colour: str = "grey"

    def __post_init__(self) -> None:
        _text(self.id, "BodySnapshot.id")
        _set(self, "kind", _enum(self.kind, ObjectKind, "BodySnapshot.kind"))
        _set(self, "size_m", _vec3(self.size_m, "BodySnapshot.size_m"))
        _set(self, "center_m", _vec3(self.center_m, "BodySnapshot.center_m"))
        _set(self, "yaw_rad", _number(self.yaw_rad, "BodySnapshot.yaw_rad"))
        _text(self.colour, "BodySnapshot.colour")

    def _to_native(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "kind": self.kind.value,
            "colour": self.colour,
            "size_m": _xyz(self.size_m),
            "center_m": _xyz(self.center_m),
            "yaw_rad": self.yaw_rad,
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> BodySnapshot:
        return _trusted(
            BodySnapshot,
            id=d["id"],
            kind=ObjectKind(d["kind"]),
            colour=d["colour"],
            size_m=_from_xyz(d["size_m"]),
            center_m=_from_xyz(d["center_m"]),
            yaw_rad=float(d["yaw_rad"]),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class WorldSnapshot:
    """The whole world in ground truth at one instant: for recording and visualisation, never planning."""

    time_s: float
    robot_center_m: Vec3
    """Robot body centre."""
    robot_yaw_rad: float = 0.0
    bodies: Sequence[BodySnapshot] = ()

    def __post_init__(self) -> None:
        _set(self, "time_s", _number(self.time_s, "WorldSnapshot.time_s"))
        _set(self, "robot_center_m", _vec3(self.robot_center_m, "WorldSnapshot.robot_center_m"))
        _set(self, "robot_yaw_rad", _number(self.robot_yaw_rad, "WorldSnapshot.robot_yaw_rad"))
        bodies = _items(self.bodies, BodySnapshot, "WorldSnapshot.bodies")
        _set(self, "bodies", tuple(sorted(bodies, key=lambda b: b.id)))

    def _to_native(self) -> dict[str, Any]:
        return {
            "time_s": self.time_s,
            "robot_center_m": _xyz(self.robot_center_m),
            "robot_yaw_rad": self.robot_yaw_rad,
            "bodies": [b._to_native() for b in self.bodies],
        }

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> WorldSnapshot:
        return _trusted(
            WorldSnapshot,
            time_s=float(d["time_s"]),
            robot_center_m=_from_xyz(d["robot_center_m"]),
            robot_yaw_rad=float(d["robot_yaw_rad"]),
            bodies=tuple(BodySnapshot._from_native(b) for b in d["bodies"]),
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class RoleStats:
    """Language-model use of one planner role in one episode."""

    calls: int
    prompt_tokens: int
    completion_tokens: int
    cost_usd: float
    invalid_answers: int

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> RoleStats:
        return RoleStats(
            calls=d["calls"],
            prompt_tokens=d["prompt_tokens"],
            completion_tokens=d["completion_tokens"],
            cost_usd=float(d["cost_usd"]),
            invalid_answers=d["invalid_answers"],
        )


@dataclass(frozen=True, kw_only=True, slots=True)
class EpisodeSummary:
    """The result of one episode (`arbornav_planner::EpisodeSummary`)."""

    scenario: str
    method: str
    seed: int
    success: bool
    """Goal reached within the primitive budget."""
    plan_length: int
    """Executed primitives, failed ones included."""
    replans: int
    roles: Mapping[str, RoleStats]
    cost_usd: float
    sim_time_s: float
    wall_time_s: float
    end_reason: str
    """Why the episode ended ("goal reached", "environment failed: execute() raised ...", ...)."""

    @property
    def llm_calls(self) -> int:
        return sum(r.calls for r in self.roles.values())

    @staticmethod
    def _from_native(d: Mapping[str, Any]) -> EpisodeSummary:
        return EpisodeSummary(
            scenario=d["scenario"],
            method=d["method"],
            seed=d["seed"],
            success=d["success"],
            plan_length=d["plan_length"],
            replans=d["replans"],
            roles={k: RoleStats._from_native(v) for k, v in d["roles"].items()},
            cost_usd=float(d["cost_usd"]),
            sim_time_s=float(d["sim_time_s"]),
            wall_time_s=float(d["wall_time_s"]),
            end_reason=d["end_reason"],
        )
