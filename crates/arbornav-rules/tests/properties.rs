//! Properties of the feasibility rules and the search on random scenes: nothing panics, `check` and
//! `apply` agree, failures change nothing, every plan the search returns replays to the goal.

mod common;

use arbornav_core::{ObjectId, Primitive, Side, Target, Vec2, Vec3};
use arbornav_rules::{ModelObject, SceneModel, SearchLimits, candidate_primitives, shortest_plans};
use common::scenes::{model, platform, robot_at};
use proptest::prelude::*;

fn scene() -> impl Strategy<Value = SceneModel> {
    let boxes = prop::collection::vec((0.5f64..7.5, 0.5f64..5.5, 0.1f64..0.3, any::<bool>()), 0..4);
    (boxes, 0.5f64..7.5, 0.5f64..5.5, 5.5f64..7.0, 1.5f64..4.5).prop_map(
        |(boxes, rx, ry, px, py)| {
            let mut objects: Vec<ModelObject> = boxes
                .into_iter()
                .enumerate()
                .map(|(k, (x, y, h, movable))| {
                    ModelObject::new_box(
                        format!("box_{k}"),
                        Vec2::new(x, y),
                        Vec3::new(0.6, 0.5, h),
                        movable,
                    )
                })
                .collect();
            objects.push(platform(px, py));
            model(8.0, 6.0, robot_at(rx, ry), objects)
        },
    )
}

fn wild_primitive() -> impl Strategy<Value = Primitive> {
    let coord = prop_oneof![-2.0f64..10.0, Just(f64::NAN), Just(f64::INFINITY)];
    let id = prop_oneof![
        Just("box_0"),
        Just("box_1"),
        Just("platform"),
        Just("ghost")
    ];
    let side = prop_oneof![
        Just(Side::North),
        Just(Side::South),
        Just(Side::East),
        Just(Side::West)
    ];
    let target = prop_oneof![
        (coord.clone(), coord).prop_map(|(x, y)| Target::point(x, y)),
        (id.clone(), side).prop_map(|(o, s)| Target::beside(o, s)),
    ];
    prop_oneof![
        target.clone().prop_map(Primitive::walk_to),
        (id.clone(), target).prop_map(|(o, t)| Primitive::push_to(o, t)),
        id.prop_map(Primitive::climb_onto),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn feasible_each_accepts_exactly_what_check_accepts(m in scene(), extra in prop::collection::vec(wild_primitive(), 0..6)) {
        // Walks answered from one distance field (as in the search) against A* one walk at a time.
        let mut prims: Vec<Primitive> = candidate_primitives(&m)
            .into_iter()
            .filter(|p| !matches!(p, Primitive::PushTo { .. }))
            .collect();
        prims.extend(extra.into_iter().filter(|p| !matches!(p, Primitive::PushTo { .. })));
        let each = m.feasible_each(&prims);
        prop_assert_eq!(each.len(), prims.len());
        for (p, ok) in prims.iter().zip(each) {
            prop_assert_eq!(m.check(p).is_ok(), ok, "{}", p);
        }
    }

    #[test]
    fn check_and_apply_agree_and_failures_change_nothing(m in scene(), extra in prop::collection::vec(wild_primitive(), 0..6)) {
        let mut prims = candidate_primitives(&m);
        prims.extend(extra);
        for p in prims.iter().take(40) {
            let checked = m.check(p);
            let mut after = m.clone();
            let applied = after.apply(p);
            prop_assert_eq!(&checked, &applied);
            match applied {
                Ok(e) => {
                    prop_assert!(e.duration_s.is_finite() && e.duration_s >= 0.0);
                    prop_assert_eq!(&after.robot, &e.robot);
                }
                Err(_) => prop_assert_eq!(&after, &m),
            }
        }
    }

    #[test]
    fn every_plan_found_replays_to_the_goal(m in scene()) {
        let goal = ObjectId::new("platform");
        let limits = SearchLimits { max_len: 5, max_plans: 4, max_expansions: 200, slack_len: 0 };
        let r = shortest_plans(&m, &goal, &limits);
        for w in r.plans.windows(2) {
            prop_assert!(w[0].len() <= w[1].len());
        }
        for plan in &r.plans {
            let mut w = m.clone();
            for p in &plan.primitives {
                let applied = w.apply(p);
                prop_assert!(applied.is_ok(), "{} fails at {}: {:?}", plan.key(), p, applied);
            }
            prop_assert!(w.goal_reached(&goal), "{}", plan.key());
        }
    }
}
