//! Skill feasibility and shortest-plan search on hand-built scene models.

use arbornav_core::{
    FailureReason, ObjectId, Primitive, Rect, RobotSpec, RobotState, Side, Target, Vec2, Vec3,
};
use arbornav_rules::{ModelObject, SceneModel, SearchLimits, shortest_plans};

fn room(w: f64, h: f64) -> Vec<Vec2> {
    vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(w, 0.0),
        Vec2::new(w, h),
        Vec2::new(0.0, h),
    ]
}

fn robot_at(x: f64, y: f64) -> RobotState {
    RobotState {
        position_m: Vec3::new(x, y, 0.0),
        yaw_rad: 0.0,
        standing_on: None,
    }
}

fn model(w: f64, h: f64, robot: RobotState, objects: Vec<ModelObject>) -> SceneModel {
    SceneModel::new(
        room(w, h),
        Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(w, h),
        },
        RobotSpec::default(),
        robot,
        objects,
    )
}

fn wall(id: &str, x0: f64, y0: f64, x1: f64, y1: f64) -> ModelObject {
    ModelObject::new_wall(
        id,
        Rect {
            min: Vec2::new(x0, y0),
            max: Vec2::new(x1, y1),
        },
        1.0,
    )
}

fn cube(id: &str, x: f64, y: f64, h: f64, movable: bool) -> ModelObject {
    ModelObject::new_box(id, Vec2::new(x, y), Vec3::new(0.6, 0.6, h), movable)
}

fn platform(x: f64, y: f64) -> ModelObject {
    ModelObject::new_platform("platform", Vec2::new(x, y), Vec3::new(2.0, 2.0, 0.40))
}

fn reason(m: &SceneModel, p: &Primitive) -> FailureReason {
    match m.check(p) {
        Ok(e) => panic!("{p} should fail, got {e:?}"),
        Err(e) => e.reason,
    }
}

/// Replays a plan with `apply` and says whether it ends on the goal.
fn replays(m: &SceneModel, plan: &[Primitive], goal: &str) -> bool {
    let mut m = m.clone();
    for p in plan {
        if let Err(e) = m.apply(p) {
            panic!("plan step {p} failed: {e}");
        }
    }
    m.goal_reached(&ObjectId::new(goal))
}

#[test]
fn walking_goes_around_an_obstacle() {
    let m = model(
        6.0,
        4.0,
        robot_at(1.0, 1.0),
        vec![wall("w", 2.8, 0.0, 3.2, 3.0)],
    );
    let e = m
        .check(&Primitive::walk_to(Target::point(5.0, 1.0)))
        .unwrap();
    assert_eq!(e.robot.position_m.xy(), Vec2::new(5.0, 1.0));
    let len: f64 = e.robot_path.windows(2).map(|w| w[0].distance(w[1])).sum();
    assert!(
        len > 5.5,
        "the path must go round the wall's north end, length {len}"
    );
    // path costs are integer grid costs: within 0.1 % of the waypoints' length
    assert!((e.duration_s * RobotSpec::default().walk_speed_m_s - len).abs() < 1e-3 * len);
    assert!(e.robot_path.iter().any(|p| p.y > 3.2));
    let path = m
        .walk_path(Vec2::new(1.0, 1.0), Vec2::new(5.0, 1.0))
        .unwrap();
    assert_eq!(path, e.robot_path);
}

#[test]
fn a_corridor_narrower_than_the_robot_is_impassable() {
    // wall across the room with a gap at y 1.6..gap_top
    let with_gap = |gap: f64| {
        model(
            6.0,
            4.0,
            robot_at(1.0, 2.0),
            vec![
                wall("south", 2.8, 0.0, 3.2, 1.6),
                wall("north", 2.8, 1.6 + gap, 3.2, 4.0),
            ],
        )
    };
    let go = Primitive::walk_to(Target::point(5.0, 2.0));
    assert_eq!(reason(&with_gap(0.35), &go), FailureReason::Unreachable);
    assert!(with_gap(0.8).check(&go).is_ok());
}

#[test]
fn walk_targets_are_validated() {
    let m = model(
        6.0,
        4.0,
        robot_at(1.0, 1.0),
        vec![cube("b", 3.0, 2.0, 0.2, true)],
    );
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(9.0, 1.0))),
        FailureReason::OutsideArea
    );
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(f64::NAN, 1.0))),
        FailureReason::InvalidTarget
    );
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(3.0, 2.0))),
        FailureReason::Blocked
    );
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(0.1, 1.0))),
        FailureReason::OutsideArea
    );
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::beside("ghost", Side::West))),
        FailureReason::UnknownObject
    );
    let e = m
        .check(&Primitive::walk_to(Target::beside("b", Side::West)))
        .unwrap();
    let expected = 3.0 - 0.3 - RobotSpec::default().clearance_radius_m() - 0.05;
    assert!(
        (e.robot.position_m.x - expected).abs() < 1e-9 && (e.robot.position_m.y - 2.0).abs() < 1e-9
    );
}

#[test]
fn the_platform_is_too_high_from_the_ground_but_a_box_makes_a_stair() {
    // platform x 3..5; the robot stands beside its west side
    let mut m = model(8.0, 5.0, robot_at(2.6, 1.4), vec![platform(4.0, 2.5)]);
    assert_eq!(
        reason(&m, &Primitive::climb_onto("platform")),
        FailureReason::TooHigh
    );
    // a 0.21 m box touching the platform's west side (gap 0.02)
    m.objects
        .push(cube("blue_box", 3.0 - 0.02 - 0.3, 2.5, 0.21, false));
    m.objects.sort_by(|a, b| a.id.cmp(&b.id));
    m.apply(&Primitive::walk_to(Target::beside("blue_box", Side::West)))
        .unwrap();
    m.apply(&Primitive::climb_onto("blue_box")).unwrap();
    assert_eq!(m.robot.standing_on, Some(ObjectId::new("blue_box")));
    assert!((m.robot.position_m.z - 0.21).abs() < 1e-9);
    // climbing down is not a skill; walking off the top is not possible
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(1.0, 1.0))),
        FailureReason::Unreachable
    );
    assert_eq!(
        reason(&m, &Primitive::push_to("blue_box", Target::point(1.0, 1.0))),
        FailureReason::WrongLevel
    );
    let e = m.apply(&Primitive::climb_onto("platform")).unwrap();
    assert!(e.detail.contains("0.19"), "{}", e.detail);
    assert!(m.goal_reached(&ObjectId::new("platform")));
    assert_eq!(
        reason(&m, &Primitive::climb_onto("blue_box")),
        FailureReason::WrongLevel
    );
}

#[test]
fn climbing_needs_the_robot_beside_and_room_on_top() {
    let thin = ModelObject::new_box("thin", Vec2::new(2.0, 2.0), Vec3::new(0.25, 1.0, 0.2), true);
    let m = model(
        6.0,
        4.0,
        robot_at(1.5, 2.0),
        vec![
            thin,
            cube("far", 5.0, 2.0, 0.2, true),
            wall("w", 1.0, 3.0, 3.0, 3.3),
        ],
    );
    assert_eq!(
        reason(&m, &Primitive::climb_onto("thin")),
        FailureReason::NoRoom
    );
    assert_eq!(
        reason(&m, &Primitive::climb_onto("far")),
        FailureReason::NotBeside
    );
    assert_eq!(
        reason(&m, &Primitive::climb_onto("w")),
        FailureReason::InvalidTarget
    );
    assert_eq!(
        reason(&m, &Primitive::climb_onto("ghost")),
        FailureReason::UnknownObject
    );
}

#[test]
fn pushing_an_immovable_box_fails_only_after_the_approach_and_changes_nothing() {
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 2.5),
        vec![cube("blue_box", 3.0, 2.5, 0.21, false), platform(6.5, 2.5)],
    );
    let push = Primitive::push_to("blue_box", Target::beside("platform", Side::West));
    let mut after = m.clone();
    let err = after.apply(&push).unwrap_err();
    assert_eq!(err.reason, FailureReason::Immovable);
    assert!(err.detail.contains("did not move"), "{}", err.detail);
    assert!(err.duration_s > 0.0, "the robot walked there and tried");
    assert_eq!(after, m, "a failed push changes nothing");
    // the same box, with its approach side walled in: the robot never gets to try
    let mut boxed_in = m.clone();
    boxed_in.objects.push(wall("w", 2.0, 1.5, 2.4, 3.5));
    boxed_in.objects.sort_by(|a, b| a.id.cmp(&b.id));
    assert_eq!(reason(&boxed_in, &push), FailureReason::Unreachable);
}

#[test]
fn pushes_are_blocked_by_other_objects_and_the_area() {
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 2.5),
        vec![
            cube("red_box", 3.0, 2.5, 0.18, true),
            cube("blue_box", 5.0, 2.5, 0.21, true),
            wall("w", 0.0, 4.0, 8.0, 5.0),
        ],
    );
    // straight east through the blue box
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(7.0, 2.5))),
        FailureReason::Blocked
    );
    // onto the blue box
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(4.8, 2.5))),
        FailureReason::Blocked
    );
    // what stood in the way is data, not only words of the detail
    for to in [Target::point(7.0, 2.5), Target::point(4.8, 2.5)] {
        let e = m.check(&Primitive::push_to("red_box", to)).unwrap_err();
        assert_eq!(e.blockers, vec![ObjectId::new("blue_box")], "{e}");
        assert!(e.detail.contains("blue_box"), "{e}");
    }
    assert!(
        m.check(&Primitive::push_to("red_box", Target::point(9.0, 2.5)))
            .unwrap_err()
            .blockers
            .is_empty()
    );
    // outside the area, and partly outside it
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(9.0, 2.5))),
        FailureReason::OutsideArea
    );
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(3.0, 0.1))),
        FailureReason::OutsideArea
    );
    // walls, platforms and unknown objects
    assert_eq!(
        reason(&m, &Primitive::push_to("w", Target::point(3.0, 1.0))),
        FailureReason::InvalidTarget
    );
    assert_eq!(
        reason(&m, &Primitive::push_to("ghost", Target::point(3.0, 1.0))),
        FailureReason::UnknownObject
    );
    assert_eq!(
        reason(
            &m,
            &Primitive::push_to("red_box", Target::beside("red_box", Side::East))
        ),
        FailureReason::InvalidTarget
    );
    // a free straight push: the robot ends behind the box
    let mut ok = m.clone();
    let e = ok
        .apply(&Primitive::push_to("red_box", Target::point(3.0, 1.0)))
        .unwrap();
    assert_eq!(
        e.moved,
        Some((ObjectId::new("red_box"), Vec2::new(3.0, 1.0)))
    );
    let behind = 1.0 + 0.3 + RobotSpec::default().clearance_radius_m() + 0.05;
    assert!(
        (e.robot.position_m.y - behind).abs() < 1e-9 && (e.robot.position_m.x - 3.0).abs() < 1e-9
    );
    assert_eq!(
        ok.object(&ObjectId::new("red_box")).unwrap().center(),
        Vec2::new(3.0, 1.0)
    );
}

#[test]
fn a_blocked_diagonal_push_takes_an_l() {
    // a wall north-east of the box blocks the diagonal; east then north is free
    let m = model(
        8.0,
        6.0,
        robot_at(1.0, 1.0),
        vec![
            cube("red_box", 2.0, 1.0, 0.18, true),
            wall("w", 2.6, 1.6, 4.0, 4.0),
        ],
    );
    let e = m
        .check(&Primitive::push_to("red_box", Target::point(5.0, 4.0)))
        .unwrap();
    assert!(
        e.detail.contains("L-shaped: east then north"),
        "{}",
        e.detail
    );
    assert!(
        e.robot.position_m.y < 4.0 && (e.robot.position_m.x - 5.0).abs() < 1e-9,
        "behind the box, south of it"
    );
    // the diagonal itself is free without the wall
    let open = model(
        8.0,
        6.0,
        robot_at(1.0, 1.0),
        vec![cube("red_box", 2.0, 1.0, 0.18, true)],
    );
    let e = open
        .check(&Primitive::push_to("red_box", Target::point(5.0, 4.0)))
        .unwrap();
    assert!(!e.detail.contains("L-shaped"), "{}", e.detail);
}

#[test]
fn search_finds_the_single_box_stair() {
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 1.0),
        vec![cube("red_box", 2.5, 3.5, 0.18, true), platform(6.0, 2.5)],
    );
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete);
    let best = &r.plans[0];
    assert_eq!(
        best.len(),
        3,
        "push beside the platform, climb the box, climb the platform: {}",
        best.key()
    );
    assert!(
        matches!(&best.primitives[0], Primitive::PushTo { object, .. } if object.as_str() == "red_box")
    );
    assert!(r.plans.len() > 1, "several sides of the platform work");
    for w in r.plans.windows(2) {
        assert!((w[0].len(), w[0].cost_s) <= (w[1].len(), w[1].cost_s));
    }
    for p in &r.plans {
        assert!(replays(&m, &p.primitives, "platform"), "{}", p.key());
    }
}

#[test]
fn search_uses_a_box_already_in_place_with_a_walk() {
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 1.0),
        vec![cube("green_box", 4.7, 2.5, 0.20, false), platform(6.0, 2.5)],
    );
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete);
    let keys: Vec<String> = r.plans.iter().map(|p| p.key()).collect();
    assert_eq!(
        keys[0],
        "walk_to beside green_box (west side) ; climb_onto green_box ; climb_onto platform",
        "{keys:?}"
    );
    assert!(replays(&m, &r.plans[0].primitives, "platform"));
}

#[test]
fn search_builds_a_two_box_staircase() {
    // a 0.55 m platform needs 0.15 -> 0.35 -> 0.55
    let mut p = platform(6.0, 2.5);
    p.height_m = 0.55;
    let m = model(
        9.0,
        6.0,
        robot_at(1.0, 1.0),
        vec![
            cube("low", 2.0, 4.5, 0.15, true),
            cube("high", 3.5, 1.0, 0.35, true),
            p,
        ],
    );
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete, "expanded {}", r.expanded);
    let best = &r.plans[0];
    assert_eq!(best.len(), 5, "{}", best.key());
    assert!(replays(&m, &best.primitives, "platform"));
}

#[test]
fn search_proves_an_enclosed_robot_cannot_succeed() {
    let m = model(
        8.0,
        6.0,
        robot_at(1.5, 1.5),
        vec![
            wall("n", 0.5, 2.5, 2.5, 2.8),
            wall("s", 0.5, 0.2, 2.5, 0.5),
            wall("e", 2.5, 0.2, 2.8, 2.8),
            wall("w", 0.2, 0.2, 0.5, 2.8),
            cube("red_box", 4.0, 4.0, 0.2, true),
            platform(6.0, 3.0),
        ],
    );
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete && r.plans.is_empty(), "{r:?}");
}

#[test]
fn search_proves_infeasibility_when_no_heights_chain_up() {
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 1.0),
        vec![cube("flat", 3.0, 3.0, 0.1, true), platform(6.0, 2.5)],
    );
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete && r.plans.is_empty() && r.expanded == 0);
}

/// In the spirit of the paper's scenario 1: a transverse wall with two 0.8 m corridors, the immovable blue
/// box in the nearer one, the movable red box in the other, the platform east.
fn s1_like() -> SceneModel {
    model(
        10.0,
        6.0,
        robot_at(1.0, 3.6),
        vec![
            wall("wall_north", 4.0, 5.4, 5.0, 6.0),
            wall("wall_middle", 4.0, 1.4, 5.0, 4.6),
            wall("wall_south", 4.0, 0.0, 5.0, 0.6),
            cube("blue_box", 4.5, 5.0, 0.21, false),
            cube("red_box", 4.5, 1.0, 0.18, true),
            platform(8.0, 3.0),
        ],
    )
}

#[test]
fn s1_like_the_shortest_plan_pushes_the_red_box() {
    let m = s1_like();
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete);
    let best = &r.plans[0];
    assert_eq!(best.len(), 3, "{}", best.key());
    assert!(
        matches!(&best.primitives[0], Primitive::PushTo { object, .. } if object.as_str() == "red_box"),
        "{}",
        best.key()
    );
    for p in &r.plans {
        assert!(replays(&m, &p.primitives, "platform"), "{}", p.key());
    }
    // pushing the blue box fails as the paper's robot found out
    let push_blue = Primitive::push_to("blue_box", Target::beside("platform", Side::West));
    assert_eq!(reason(&m, &push_blue), FailureReason::Immovable);
}

#[test]
fn s1_like_belief_search_is_quick_and_considers_both_boxes() {
    let mut m = s1_like();
    for o in &mut m.objects {
        if o.kind == arbornav_core::ObjectKind::Box {
            o.movable = true; // movability unknown: assumed movable
        }
    }
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::quick());
    assert!(r.complete, "expanded {}", r.expanded);
    assert_eq!(r.plans[0].len(), 3);
    let pushed: std::collections::BTreeSet<String> = r
        .plans
        .iter()
        .filter_map(|p| match &p.primitives[0] {
            Primitive::PushTo { object, .. } => Some(object.to_string()),
            _ => None,
        })
        .collect();
    assert!(pushed.contains("red_box"), "{pushed:?}");
}

#[test]
fn an_l_shaped_area_is_respected_by_walks_and_pushes() {
    // an L: the north-east quarter (x > 3, y > 2) is outside the area
    let area = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(6.0, 0.0),
        Vec2::new(6.0, 2.0),
        Vec2::new(3.0, 2.0),
        Vec2::new(3.0, 4.0),
        Vec2::new(0.0, 4.0),
    ];
    let m = SceneModel::new(
        area,
        Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(6.0, 4.0),
        },
        RobotSpec::default(),
        robot_at(1.0, 3.0),
        vec![cube("red_box", 1.5, 1.0, 0.18, true)],
    );
    // round the corner: from the north-west arm to the east arm
    let e = m
        .check(&Primitive::walk_to(Target::point(5.0, 1.0)))
        .unwrap();
    let r = RobotSpec::default().clearance_radius_m();
    for w in e.robot_path.windows(2) {
        for k in 0..=10 {
            let p = w[0] + (w[1] - w[0]) * (k as f64 / 10.0);
            // grid steps between free cells may clip a reflex corner of the area by a hair, never more
            let notch = Rect {
                min: Vec2::new(3.0, 2.0),
                max: Vec2::new(6.0, 4.0),
            };
            assert!(
                notch.distance_to_point(p) > r - 0.02,
                "the path cuts the corner at {p:?}"
            );
        }
    }
    assert_eq!(
        reason(&m, &Primitive::walk_to(Target::point(5.0, 3.0))),
        FailureReason::OutsideArea
    );
    // the box may go east along the south arm but not into the missing quarter
    assert!(
        m.check(&Primitive::push_to("red_box", Target::point(4.5, 1.0)))
            .is_ok()
    );
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(4.5, 3.0))),
        FailureReason::OutsideArea
    );
}

#[test]
fn beliefs_assume_untried_boxes_movable() {
    use arbornav_core::{Movability, ObjectKind, Observation, PerceivedObject, TaskSpec};
    let seen = |id: &str, movable: Movability| PerceivedObject {
        id: ObjectId::new(id),
        kind: ObjectKind::Box,
        colour: "red".into(),
        size_m: Vec3::new(0.6, 0.6, 0.18),
        position_m: Vec3::new(3.0, 2.0, 0.0),
        size_sigma_m: 0.01,
        position_sigma_m: 0.0,
        movable,
        visible: true,
        last_seen_step: 0,
    };
    let task = TaskSpec {
        name: "t".into(),
        instruction: "climb".into(),
        goal_object: ObjectId::new("platform"),
        bounds: Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(6.0, 4.0),
        },
        area: room(6.0, 4.0),
        robot: RobotSpec::default(),
        max_primitives: 10,
    };
    let obs = Observation {
        step: 0,
        time_s: 0.0,
        robot: robot_at(1.0, 1.0),
        objects: vec![
            seen("z_box", Movability::Unknown),
            seen("a_box", Movability::Immovable),
        ],
        new_objects: vec![],
        revised_objects: vec![],
        seen_on_the_way: Vec::new(),
    };
    let m = SceneModel::from_observation(&task, &obs);
    let ids: Vec<&str> = m.objects.iter().map(|o| o.id.as_str()).collect();
    assert_eq!(ids, ["a_box", "z_box"], "sorted by id");
    assert!(!m.objects[0].movable && m.objects[1].movable);
    assert_eq!(
        m.object(&ObjectId::new("z_box")).unwrap().footprint,
        Rect::from_center(Vec2::new(3.0, 2.0), 0.6, 0.6)
    );
}

#[test]
fn a_belief_box_that_seems_to_overlap_a_wall_can_still_be_pushed_away() {
    // the box appears 2 cm into the wall north of it
    let m = model(
        8.0,
        5.0,
        robot_at(1.0, 2.0),
        vec![
            cube("red_box", 3.0, 2.0, 0.18, true),
            wall("w", 2.0, 2.28, 4.0, 2.6),
        ],
    );
    // along the wall: the sweep starts touching it (after the noise tolerance) and moves away
    assert!(
        m.check(&Primitive::push_to("red_box", Target::point(5.0, 2.0)))
            .is_ok()
    );
    // into it: blocked; away from it: no room for the robot between box and wall
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(3.0, 3.5))),
        FailureReason::Blocked
    );
    assert_eq!(
        reason(&m, &Primitive::push_to("red_box", Target::point(3.0, 1.0))),
        FailureReason::Unreachable
    );
}

#[test]
fn a_box_is_lined_up_with_the_gap_it_must_go_through() {
    // The belief of suite scene l1-s2026-024 after the robot had seen every box: a wall at x 4.8-5.0 with one
    // 1.0 m gap (y 2.9-3.9), the platform behind it, the stair boxes in front. No box stands in line with
    // the gap, and no "beside" target puts one there: the box nearest to it pushed beside another ends 1.5
    // cm short of clearing the wall's end. Before the search lined boxes up with gaps, it found no plan
    // within its 5 000 expansions (the robot explored until its primitives ran out, in 8 of 10 runs).
    let sized = |id: &str, x: f64, y: f64, s: (f64, f64, f64)| {
        ModelObject::new_box(id, Vec2::new(x, y), Vec3::new(s.0, s.1, s.2), true)
    };
    let m = model(
        8.5,
        5.0,
        robot_at(3.5, 2.5),
        vec![
            wall("barrier_a1", 4.8, 3.9, 5.0, 5.0),
            wall("barrier_a2", 4.8, 0.0, 5.0, 2.9),
            sized("black_box", 1.89, 1.26, (0.55, 0.51, 0.18)),
            sized("purple_box", 2.73, 1.29, (0.64, 0.63, 0.17)),
            sized("white_box", 0.94, 2.08, (0.52, 0.58, 0.19)),
            ModelObject::new_platform("platform", Vec2::new(6.86, 2.69), Vec3::new(1.9, 2.1, 0.34)),
        ],
    );
    let result = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(result.complete);
    let best = result.plans.first().expect("a plan");
    assert_eq!(best.len(), 4, "{:?}", best.primitives);
    // its first push puts a box on the gap's middle line, y = 3.40
    match &best.primitives[0] {
        Primitive::PushTo {
            target: Target::Point { y, .. },
            ..
        } => assert!((y - 3.4).abs() < 1e-9, "{:?}", best.primitives),
        p => panic!("the plan should start with a push to a point, not {p}"),
    }
    let mut after = m.clone();
    for p in &best.primitives {
        after.apply(p).unwrap();
    }
    assert!(after.goal_reached(&ObjectId::new("platform")));
}
