"""A pure-Python environment solved by the planner: a small kinematic world written here, no simulator.

The Python twin of examples/custom_environment.rs. The robot must get onto a 0.40 m loading dock but can
climb only 0.25 m. A pallet (0.20 m) in the yard would make a fine step, but it is bolted down; a light
crate (0.18 m) stands out of sight behind a shelf. The planner's first idea pushes the pallet; the failure
teaches it the pallet is immovable, it goes to look, sees the crate, and uses it.

`Dock` implements arbornav's environment protocol: `task()`, `observe()`, `execute(primitive)`,
`goal_reached()`, and `snapshot()` for the recording. Its "controller" moves the robot and the boxes
kinematically (states set directly, with simple rules for walking, pushing and climbing); its
"perception" reports what is in range and not hidden behind something taller. In a real stack, `execute`
would call your skills and `observe` your perception (docs/python.md shows IsaacLab and MuJoCo).

    python examples/python/custom_env.py [--record dock.mcap] [--seed 7]

Exits 0 when the robot reaches the dock.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import arbornav
from arbornav import (
    FailureReason,
    Movability,
    ObjectKind,
    Observation,
    PerceivedObject,
    Primitive,
    Rect,
    RobotSpec,
    RobotState,
    Side,
    SkillKind,
    SkillOutcome,
    Target,
    TaskSpec,
    WorldSnapshot,
)

NORMALS: dict[Side, tuple[float, float]] = {
    Side.NORTH: (0.0, 1.0),
    Side.SOUTH: (0.0, -1.0),
    Side.EAST: (1.0, 0.0),
    Side.WEST: (-1.0, 0.0),
}


@dataclass
class Body:
    """A body of the ground truth: an axis-aligned box standing on the ground."""

    id: str
    kind: ObjectKind
    x: float
    y: float
    sx: float
    sy: float
    height: float
    movable: bool = False

    def rect(self, margin: float = 0.0) -> Rect:
        return Rect.from_center((self.x, self.y), self.sx + 2 * margin, self.sy + 2 * margin)

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        r = self.rect(margin)
        return r.min[0] <= x <= r.max[0] and r.min[1] <= y <= r.max[1]

    def distance(self, x: float, y: float) -> float:
        """From a point to the footprint (0 inside)."""
        dx = max(abs(x - self.x) - self.sx / 2, 0.0)
        dy = max(abs(y - self.y) - self.sy / 2, 0.0)
        return math.hypot(dx, dy)

    def half_extent(self, side: Side) -> float:
        return self.sx / 2 if side in (Side.EAST, Side.WEST) else self.sy / 2


class Dock:
    """The embedder's world: ground truth, what the robot has seen, and what it learned by pushing."""

    def __init__(self) -> None:
        self.width, self.depth = 9.0, 6.0
        self.robot = RobotSpec()
        self.bodies: dict[str, Body] = {
            b.id: b
            for b in [
                Body("dock", ObjectKind.PLATFORM, 7.5, 3.0, 2.0, 3.0, 0.40),
                Body("pallet", ObjectKind.BOX, 4.5, 3.0, 0.8, 0.8, 0.20, movable=False),
                Body("crate", ObjectKind.BOX, 3.0, 0.9, 0.6, 0.6, 0.18, movable=True),
                Body("shelf", ObjectKind.WALL, 2.0, 1.8, 1.6, 0.4, 1.8),
            ]
        }
        self.x, self.y, self.yaw = 1.0, 4.5, 0.0
        self.on: str | None = None
        self.seen: list[str] = []
        self.learned: dict[str, Movability] = {}
        self.step = 0
        self.time_s = 0.0

    # ---- the protocol -----------------------------------------------------------------------------

    def task(self) -> TaskSpec:
        area = [(0.0, 0.0), (self.width, 0.0), (self.width, self.depth), (0.0, self.depth)]
        return TaskSpec(
            name="dock",
            instruction="Get on top of the loading dock. It is 0.40 m high; you can climb at most 0.25 m.",
            goal_object="dock",
            bounds=Rect(min=(0.0, 0.0), max=(self.width, self.depth)),
            area=area,
            robot=self.robot,
            max_primitives=10,
        )

    def observe(self) -> Observation:
        visible = [b.id for b in self.bodies.values() if self.visible(b)]
        new = [i for i in visible if i not in self.seen]
        self.seen.extend(new)
        objects = [
            PerceivedObject(
                id=b.id,
                kind=b.kind,
                colour="brown" if b.kind == ObjectKind.BOX else "grey",
                size_m=(b.sx, b.sy, b.height),
                position_m=(b.x, b.y, 0.0),
                movable=self.learned.get(b.id, Movability.UNKNOWN),
                visible=b.id in visible,
                last_seen_step=self.step,
            )
            for b in self.bodies.values()
            if b.id in self.seen
        ]
        return Observation(
            step=self.step,
            time_s=self.time_s,
            robot=RobotState(position_m=(self.x, self.y, self.level()), yaw_rad=self.yaw, standing_on=self.on),
            objects=objects,
            new_objects=new,
        )

    def execute(self, primitive: Primitive) -> SkillOutcome:
        self.step += 1
        for name in (primitive.object, primitive.target.object if primitive.target else None):
            if name is not None and name not in self.seen:
                return SkillOutcome.failed(FailureReason.UNKNOWN_OBJECT, f"{name} has not been seen")
        if primitive.skill == SkillKind.WALK_TO:
            assert primitive.target is not None
            outcome = self.walk_to(primitive.target)
        elif primitive.skill == SkillKind.PUSH_TO:
            assert primitive.object is not None and primitive.target is not None
            outcome = self.push_to(self.bodies[primitive.object], primitive.target)
        else:
            assert primitive.object is not None
            outcome = self.climb_onto(self.bodies[primitive.object])
        self.time_s += outcome.duration_s
        return outcome

    def goal_reached(self) -> bool:
        return self.on == "dock"

    def snapshot(self) -> WorldSnapshot:
        return WorldSnapshot(
            time_s=self.time_s,
            robot_center_m=(self.x, self.y, self.level() + self.robot.height_m / 2),
            robot_yaw_rad=self.yaw,
            bodies=[
                arbornav.BodySnapshot(
                    id=b.id,
                    kind=b.kind,
                    colour="brown" if b.kind == ObjectKind.BOX else "grey",
                    size_m=(b.sx, b.sy, b.height),
                    center_m=(b.x, b.y, b.height / 2),
                )
                for b in self.bodies.values()
            ],
        )

    # ---- perception ---------------------------------------------------------------------------------

    def level(self) -> float:
        return 0.0 if self.on is None else self.bodies[self.on].height

    def visible(self, o: Body) -> bool:
        """In range, and the straight line to the object's centre crosses nothing taller."""
        if o.distance(self.x, self.y) > self.robot.sensing_range_m:
            return False
        n = max(1, math.ceil(math.hypot(o.x - self.x, o.y - self.y) / 0.05))
        for i in range(1, n):
            px = self.x + (o.x - self.x) * i / n
            py = self.y + (o.y - self.y) * i / n
            for b in self.bodies.values():
                if b.id != o.id and b.height > o.height and b.contains(px, py) and not o.contains(px, py):
                    return False
        return True

    # ---- the controller -----------------------------------------------------------------------------

    def stand_off(self) -> float:
        """How far from a body's face the robot's centre stands beside it."""
        return self.robot.length_m / 2 + 0.05

    def resolve(self, target: Target, mover: Body | None) -> tuple[float, float]:
        """A target as a point: for walking where the robot stands, for pushing where the box's centre ends."""
        if target.type == "point":
            assert target.x is not None and target.y is not None
            return target.x, target.y
        assert target.object is not None and target.side is not None
        ref = self.bodies[target.object]
        nx, ny = NORMALS[target.side]
        gap = ref.half_extent(target.side) + (mover.half_extent(target.side) if mover else self.stand_off())
        return ref.x + nx * gap, ref.y + ny * gap

    def free(self, x: float, y: float, ignore: str | None, margin: float) -> bool:
        inside = 0.0 <= x <= self.width and 0.0 <= y <= self.depth
        return inside and not any(b.contains(x, y, margin) for b in self.bodies.values() if b.id != ignore)

    def walk_to(self, target: Target) -> SkillOutcome:
        if self.on is not None:
            return SkillOutcome.failed(FailureReason.WRONG_LEVEL, f"standing on {self.on}: climb down first")
        x, y = self.resolve(target, None)
        if not self.free(x, y, None, 0.1):
            return SkillOutcome.failed(FailureReason.BLOCKED, f"({x:.2f}, {y:.2f}) is occupied", 1.0)
        distance = math.hypot(x - self.x, y - self.y)
        self.yaw = math.atan2(y - self.y, x - self.x) if distance > 1e-6 else self.yaw
        self.x, self.y = x, y
        return SkillOutcome.succeeded(f"walked {distance:.2f} m", distance / self.robot.walk_speed_m_s)

    def push_to(self, box: Body, target: Target) -> SkillOutcome:
        if box.kind != ObjectKind.BOX:
            return SkillOutcome.failed(FailureReason.INVALID_TARGET, f"{box.id} is a {box.kind}, not a box")
        if self.on is not None:
            return SkillOutcome.failed(FailureReason.WRONG_LEVEL, f"cannot push from on top of {self.on}")
        x, y = self.resolve(target, box)
        dx, dy = x - box.x, y - box.y
        distance = math.hypot(dx, dy)
        if distance < 1e-6:
            return SkillOutcome.succeeded(f"{box.id} is already there")
        ux, uy = dx / distance, dy / distance
        # The robot walks behind the box first, whether or not the box then moves.
        back = max(box.sx, box.sy) / 2 + self.stand_off()
        self.x, self.y, self.yaw = box.x - ux * back, box.y - uy * back, math.atan2(uy, ux)
        if not box.movable:
            self.learned[box.id] = Movability.IMMOVABLE
            return SkillOutcome.failed(FailureReason.IMMOVABLE, f"{box.id} does not move", 4.0)
        corners_free = all(
            self.free(x + cx * box.sx / 2, y + cy * box.sy / 2, box.id, -0.02)
            for cx in (-1.0, 1.0)
            for cy in (-1.0, 1.0)
        )
        if not corners_free:
            return SkillOutcome.failed(FailureReason.BLOCKED, f"no room for {box.id} at ({x:.2f}, {y:.2f})", 2.0)
        box.x, box.y = x, y
        self.x, self.y = x - ux * back, y - uy * back
        self.learned[box.id] = Movability.MOVABLE
        return SkillOutcome.succeeded(f"pushed {box.id} {distance:.2f} m", distance / self.robot.push_speed_m_s)

    def climb_onto(self, body: Body) -> SkillOutcome:
        if body.kind == ObjectKind.WALL:
            return SkillOutcome.failed(FailureReason.INVALID_TARGET, f"{body.id} is a wall")
        rise = body.height - self.level()
        if rise > self.robot.max_climb_m + 1e-9:
            return SkillOutcome.failed(FailureReason.TOO_HIGH, f"{body.id} is {rise:.2f} m up", 2.0)
        if body.distance(self.x, self.y) > self.robot.reach_m:
            return SkillOutcome.failed(FailureReason.NOT_BESIDE, f"not beside {body.id}", 1.0)
        # Onto the top, as far in as the top allows, from the side the robot came from.
        self.x = min(max(self.x, body.x - body.sx / 2 + 0.2), body.x + body.sx / 2 - 0.2)
        self.y = min(max(self.y, body.y - body.sy / 2 + 0.2), body.y + body.sy / 2 - 0.2)
        self.on = body.id
        return SkillOutcome.succeeded(f"climbed {rise:.2f} m onto {body.id}", 3.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--record", default="dock.mcap", help="MCAP file to write (default: dock.mcap)")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()

    planner = arbornav.Planner(method="tree", backend="offline", k=3, gamma=0.9, seed=args.seed)
    result = arbornav.run_episode(Dock(), planner, record=args.record)
    for primitive, outcome in result.primitives():
        print(f"  {primitive} -> {'ok' if outcome.ok else f'FAILED ({outcome.failure})'}: {outcome.detail}")
    s = result.summary
    print(
        f"{'SUCCESS' if s.success else 'FAILURE'}: {s.end_reason} after {s.plan_length} primitives, "
        f"{s.replans} replan(s), {s.llm_calls} LLM calls, ${s.cost_usd:.4f} at GPT-4o prices; "
        f"recorded to {result.recording}"
    )
    return 0 if s.success else 1


if __name__ == "__main__":
    sys.exit(main())
