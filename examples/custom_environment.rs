//! Embedding the planner in your own robot stack: implement [`Environment`] for your world, pick a model,
//! run an episode. No simulator, no physics engine, no network: the world below is written here, and the
//! offline planning backend answers the planner's prompts.
//!
//! The world is a small loading dock: the robot must get onto a 0.40 m dock but can climb only 0.25 m. A
//! pallet (0.20 m) in the middle of the yard would make a fine step, but it is bolted down; a light crate
//! (0.18 m) stands out of sight behind a shelf at the start. The planner's first guess pushes the pallet;
//! the failure teaches it the pallet is immovable, the arborist prunes every branch that needs it, the robot
//! goes to look, sees the crate, and uses it. The "controller" executes primitives with the rules of
//! [`SceneModel`] (arbornav-core's perfect-controller rules); the "perception" reports what is within
//! range and not hidden behind something taller. In a real stack, `execute` would call your skills and
//! `observe` your perception.
//!
//! Run with `cargo run --example custom_environment`.

use arbornav_core::{
    Environment, FailureReason, Movability, ObjectId, ObjectKind, Observation, PerceivedObject,
    Primitive, Rect, RobotSpec, RobotState, SkillOutcome, TaskSpec, Vec2, Vec3,
};
use arbornav_planner::{EpisodeEvent, EventSink, Method, OfflineModel, Planner, TimedEvent};
use arbornav_rules::{ModelObject, SceneModel};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

/// The embedder's world: ground truth, what the robot has seen, and what it learned by pushing.
struct Dock {
    task: TaskSpec,
    truth: SceneModel,
    seen: BTreeSet<ObjectId>,
    learned: BTreeMap<ObjectId, Movability>,
    step: u32,
    time_s: f64,
}

impl Dock {
    fn new() -> Self {
        let area = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(9.0, 0.0),
            Vec2::new(9.0, 6.0),
            Vec2::new(0.0, 6.0),
        ];
        let bounds = Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(9.0, 6.0),
        };
        let robot = RobotSpec::default();
        let objects = vec![
            ModelObject::new_platform("dock", Vec2::new(7.5, 3.0), Vec3::new(2.0, 3.0, 0.40)),
            ModelObject::new_box(
                "pallet",
                Vec2::new(4.5, 3.0),
                Vec3::new(0.8, 0.8, 0.20),
                false,
            ),
            ModelObject::new_box(
                "crate",
                Vec2::new(3.0, 0.9),
                Vec3::new(0.6, 0.6, 0.18),
                true,
            ),
            ModelObject::new_wall(
                "shelf",
                Rect::from_center(Vec2::new(2.0, 1.8), 1.6, 0.4),
                1.8,
            ),
        ];
        let start = RobotState {
            position_m: Vec3::new(1.0, 4.5, 0.0),
            yaw_rad: 0.0,
            standing_on: None,
        };
        let truth = SceneModel::new(area.clone(), bounds, robot.clone(), start, objects);
        let task = TaskSpec {
            name: "dock".into(),
            instruction:
                "Get on top of the loading dock. It is 0.40 m high; you can climb at most 0.25 m."
                    .into(),
            goal_object: "dock".into(),
            bounds,
            area,
            robot,
            max_primitives: 10,
        };
        Self {
            task,
            truth,
            seen: BTreeSet::new(),
            learned: BTreeMap::new(),
            step: 0,
            time_s: 0.0,
        }
    }

    /// In range, and the straight line from the robot to the object's centre crosses nothing taller.
    fn visible(&self, o: &ModelObject) -> bool {
        let from = self.truth.robot.position_m.xy();
        if o.footprint.distance_to_point(from) > self.task.robot.sensing_range_m {
            return false;
        }
        let to = o.center();
        let n = (from.distance(to) / 0.05).ceil().max(1.0) as usize;
        !self
            .truth
            .objects
            .iter()
            .filter(|b| b.id != o.id && b.top_m() > o.top_m())
            .any(|b| {
                (1..n).any(|i| {
                    let p = from + (to - from) * (i as f64 / n as f64);
                    b.footprint.contains(p) && !o.footprint.contains(p)
                })
            })
    }
}

impl Environment for Dock {
    fn task(&self) -> &TaskSpec {
        &self.task
    }

    fn observe(&mut self) -> Observation {
        let visible: Vec<ObjectId> = self
            .truth
            .objects
            .iter()
            .filter(|o| self.visible(o))
            .map(|o| o.id.clone())
            .collect();
        let new_objects: Vec<ObjectId> = visible
            .iter()
            .filter(|id| self.seen.insert((*id).clone()))
            .cloned()
            .collect();
        let objects = self
            .truth
            .objects
            .iter()
            .filter(|o| self.seen.contains(&o.id))
            .map(|o| PerceivedObject {
                id: o.id.clone(),
                kind: o.kind,
                colour: match o.kind {
                    ObjectKind::Box => "brown".into(),
                    _ => "grey".into(),
                },
                size_m: Vec3::new(o.footprint.size().x, o.footprint.size().y, o.height_m),
                position_m: Vec3::new(o.center().x, o.center().y, o.base_z_m),
                size_sigma_m: 0.0,
                position_sigma_m: 0.0,
                movable: self
                    .learned
                    .get(&o.id)
                    .copied()
                    .unwrap_or(Movability::Unknown),
                visible: visible.contains(&o.id),
                last_seen_step: self.step,
            })
            .collect();
        Observation {
            step: self.step,
            time_s: self.time_s,
            robot: self.truth.robot.clone(),
            objects,
            new_objects,
            revised_objects: Vec::new(),
            // This environment sees only where a primitive ends.
            seen_on_the_way: Vec::new(),
        }
    }

    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        self.step += 1;
        if let Some(id) = primitive
            .objects()
            .into_iter()
            .find(|id| !self.seen.contains(*id))
        {
            return SkillOutcome::failed(
                FailureReason::UnknownObject,
                format!("{id} has not been seen"),
                0.0,
            );
        }
        let outcome = match self.truth.apply(primitive) {
            Ok(effect) => SkillOutcome::succeeded(effect.detail, effect.duration_s),
            Err(why) => SkillOutcome::failed(why.reason, why.detail, why.duration_s),
        };
        if let Primitive::PushTo { object, .. } = primitive {
            let learned = match outcome.failure {
                None => Some(Movability::Movable),
                Some(FailureReason::Immovable) => Some(Movability::Immovable),
                Some(_) => None,
            };
            if let Some(m) = learned {
                self.learned.insert(object.clone(), m);
            }
        }
        self.time_s += outcome.duration_s;
        outcome
    }

    fn goal_reached(&self) -> bool {
        self.truth.goal_reached(&self.task.goal_object)
    }
}

/// An event sink that prints the story of the episode as it happens.
struct Narrator;

impl EventSink for Narrator {
    fn on_event(&mut self, e: &TimedEvent) {
        let t = e.time_s;
        match &e.event {
            EpisodeEvent::Observed { observation, .. } if !observation.new_objects.is_empty() => {
                let names: Vec<&str> = observation
                    .new_objects
                    .iter()
                    .map(ObjectId::as_str)
                    .collect();
                println!("[{t:6.1} s] sees {}", names.join(", "));
            }
            EpisodeEvent::Tree(tree) if tree.reason != "proposed" => {
                let live = tree
                    .nodes
                    .iter()
                    .filter(|n| n.status == arbornav_planner::NodeStatus::Pending)
                    .count();
                println!(
                    "[{t:6.1} s] tree ({}): {} pending nodes, skeleton {:?}",
                    tree.reason, live, tree.selected
                );
            }
            EpisodeEvent::Executed {
                step,
                primitive,
                outcome,
                ..
            } => match outcome.failure {
                None => println!("[{t:6.1} s] step {step}: {primitive} -> ok"),
                Some(why) => println!(
                    "[{t:6.1} s] step {step}: {primitive} -> FAILED ({why}): {}",
                    outcome.detail
                ),
            },
            EpisodeEvent::Advice(a) if a.replan => {
                println!(
                    "[{t:6.1} s] advisor: {:?}, replan: {}",
                    a.cognition, a.suggestion
                )
            }
            EpisodeEvent::Arborist(edit) => {
                println!(
                    "[{t:6.1} s] arborist: prune {:?}, add {} branch(es)",
                    edit.prune,
                    edit.add.len()
                )
            }
            _ => {}
        }
    }
}

#[tokio::main(flavor = "current_thread")]
async fn main() -> Result<(), Box<dyn std::error::Error>> {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .k(3)
        .gamma(0.9)
        .seed(7)
        .build()?;
    let mut dock = Dock::new();
    let summary = planner.run_episode(&mut dock, &mut Narrator).await?;
    println!(
        "\n{}: {} after {} primitives, {} replan(s), {} LLM calls, ${:.4} at GPT-4o prices",
        if summary.success {
            "SUCCESS"
        } else {
            "FAILURE"
        },
        summary.end_reason,
        summary.plan_length,
        summary.replans,
        summary.roles.values().map(|r| r.calls).sum::<u32>(),
        summary.cost_usd
    );
    for (role, s) in &summary.roles {
        println!(
            "  {role:9} {:2} calls {:5} prompt + {:4} completion tokens",
            s.calls, s.prompt_tokens, s.completion_tokens
        );
    }
    Ok(())
}
