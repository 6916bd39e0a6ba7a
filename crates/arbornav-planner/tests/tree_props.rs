//! Properties of the primitive tree that must hold for any proposals, evaluations and edits.

#![allow(clippy::unwrap_used)]

use arbornav_core::{Primitive, Side, Target};
use arbornav_planner::{Aggregator, BackupParams, NodeStatus, OpenEnd, PrimitiveTree};
use arbornav_trace::NodeId;
use proptest::prelude::*;
use std::collections::BTreeSet;

/// A small alphabet, so that random plans share prefixes often.
fn alphabet() -> Vec<Primitive> {
    vec![
        Primitive::push_to("red_box", Target::beside("platform", Side::West)),
        Primitive::push_to("blue_box", Target::beside("platform", Side::North)),
        Primitive::walk_to(Target::beside("red_box", Side::West)),
        Primitive::walk_to(Target::point(1.0, 2.0)),
        Primitive::climb_onto("red_box"),
        Primitive::climb_onto("platform"),
    ]
}

fn plans() -> impl Strategy<Value = Vec<Vec<Primitive>>> {
    prop::collection::vec(prop::collection::vec(0..6usize, 1..5), 1..6).prop_map(|ps| {
        ps.into_iter()
            .map(|p| p.into_iter().map(|i| alphabet()[i].clone()).collect())
            .collect()
    })
}

fn params() -> impl Strategy<Value = BackupParams> {
    (
        0.0..=1.0f64,
        prop::bool::ANY,
        0.0..3.0f64,
        0.0..0.3f64,
        prop::bool::ANY,
        prop::bool::ANY,
    )
        .prop_map(
            |(gamma, sum, terminal_bonus, step_cost, costs, best_plan)| BackupParams {
                gamma,
                aggregator: if sum {
                    Aggregator::Sum
                } else {
                    Aggregator::Max
                },
                terminal_bonus,
                step_cost,
                max_reward: if costs { 0.0 } else { 1.0 },
                open_end: if best_plan {
                    OpenEnd::BestPlan
                } else {
                    OpenEnd::Nothing
                },
            },
        )
}

/// The live part of a tree as a set of key paths from the root: what merging must not depend on.
fn key_paths(t: &PrimitiveTree) -> BTreeSet<Vec<String>> {
    t.nodes()
        .filter(|n| n.is_live() && n.parent.is_some())
        .map(|n| {
            let mut path = Vec::new();
            let mut at = Some(n.id);
            while let Some(id) = at {
                let node = t.node(id).unwrap();
                if node.parent.is_some() {
                    path.push(node.key.clone());
                }
                at = node.parent;
            }
            path.reverse();
            path
        })
        .collect()
}

fn grown(plans: &[Vec<Primitive>], rewards: &[f64]) -> PrimitiveTree {
    let mut t = PrimitiveTree::new("platform".into());
    t.merge_plans(PrimitiveTree::ROOT, plans).unwrap();
    for (i, id) in t.unevaluated().into_iter().enumerate() {
        t.set_evaluation(id, rewards[i % rewards.len()], true)
            .unwrap();
    }
    t
}

proptest! {
    #[test]
    fn merging_is_order_independent(plans in plans(), rot in 0..6usize) {
        let mut a = PrimitiveTree::new("platform".into());
        a.merge_plans(PrimitiveTree::ROOT, &plans).unwrap();
        let mut shuffled = plans.clone();
        shuffled.rotate_left(rot % plans.len());
        shuffled.reverse();
        let mut b = PrimitiveTree::new("platform".into());
        b.merge_plans(PrimitiveTree::ROOT, &shuffled).unwrap();
        prop_assert_eq!(a.len(), b.len());
        prop_assert_eq!(key_paths(&a), key_paths(&b));
    }

    #[test]
    fn backup_is_idempotent(plans in plans(), rewards in prop::collection::vec(-1.0..1.0f64, 1..8), p in params()) {
        let mut t = grown(&plans, &rewards);
        t.backup(&p);
        let once: Vec<(NodeId, f64, bool)> = t.nodes().map(|n| (n.id, n.q, n.terminal)).collect();
        t.backup(&p);
        let twice: Vec<(NodeId, f64, bool)> = t.nodes().map(|n| (n.id, n.q, n.terminal)).collect();
        prop_assert_eq!(once, twice);
    }

    #[test]
    fn pruned_or_failed_nodes_are_never_selected(
        plans in plans(),
        rewards in prop::collection::vec(-1.0..1.0f64, 1..8),
        p in params(),
        kills in prop::collection::vec((0..40u32, prop::bool::ANY), 0..6),
    ) {
        let mut t = grown(&plans, &rewards);
        for (id, fail) in kills {
            let id = NodeId(id);
            if t.node(id).is_some_and(|n| n.status == NodeStatus::Pending) {
                if fail { t.mark_failed(id).unwrap(); } else { t.prune(id).unwrap(); }
            }
        }
        t.backup(&p);
        let skeleton = t.select();
        for id in &skeleton {
            prop_assert_eq!(t.node(*id).unwrap().status, NodeStatus::Pending);
        }
        // every node on the skeleton descends from a live chain: no dead ancestor either
        for id in &skeleton {
            let mut at = t.node(*id).unwrap().parent;
            while let Some(a) = at {
                prop_assert!(t.node(a).unwrap().is_live());
                at = t.node(a).unwrap().parent;
            }
        }
        // the skeleton ends at a leaf of the live tree
        if let Some(last) = skeleton.last() {
            let node = t.node(*last).unwrap();
            prop_assert!(node.children.iter().all(|c| !t.node(*c).unwrap().is_live()));
        }
    }
}
