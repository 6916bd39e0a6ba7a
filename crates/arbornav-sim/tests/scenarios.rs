//! The built-in scenarios and the scenario API: loading, task, description, source text.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{ObjectId, ObjectKind};
use arbornav_sim::{Scenario, builtin_names};
use std::path::PathBuf;

fn asset(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/scenarios")
        .join(name)
}

#[test]
fn builtins_are_the_asset_files_and_names_are_case_insensitive() {
    assert_eq!(builtin_names(), ["S1", "S2", "S3", "S4"]);
    for name in builtin_names() {
        let b = Scenario::builtin(name).unwrap();
        let lower = Scenario::builtin(&name.to_lowercase()).unwrap();
        let file = Scenario::from_path(&asset(&format!("{}.toml", name.to_lowercase()))).unwrap();
        assert_eq!(b.name, name);
        assert_eq!(
            b.source_text(),
            file.source_text(),
            "{name}: the embedded text is the asset file"
        );
        assert_eq!(b.objects, lower.objects);
        assert_eq!(b.origin, format!("builtin:{name}"));
        assert!(
            file.origin
                .ends_with(&format!("{}.toml", name.to_lowercase()))
        );
    }
}

#[test]
fn paper_heights_and_robot_limits() {
    for name in builtin_names() {
        let s = Scenario::builtin(name).unwrap();
        assert_eq!(s.robot.max_climb_m, 0.25, "{name}");
        assert_eq!(
            (s.robot.length_m, s.robot.width_m, s.robot.height_m),
            (0.70, 0.31, 0.40),
            "{name}"
        );
        assert_eq!(s.max_primitives, 10);
        let platform = s.object(&s.goal).unwrap();
        assert_eq!(platform.kind, ObjectKind::Platform);
        assert_eq!(platform.size_m.z, 0.40, "{name}");
        for o in &s.objects {
            let expected = match o.colour.as_str() {
                "blue" => Some(0.21),
                "red" => Some(0.18),
                "green" => Some(0.20),
                _ => None,
            };
            if let (ObjectKind::Box, Some(h)) = (o.kind, expected) {
                assert_eq!(o.size_m.z, h, "{name}: {}", o.id);
                assert_eq!((o.size_m.x, o.size_m.y), (0.6, 0.6), "{name}: {}", o.id);
            }
        }
        assert!(
            !s.description.trim().is_empty(),
            "{name}: say what was chosen"
        );
    }
    let s1 = Scenario::builtin("S1").unwrap();
    assert!(!s1.object(&ObjectId::new("blue_box")).unwrap().movable);
    assert!(s1.object(&ObjectId::new("red_box")).unwrap().movable);
    let s2 = Scenario::builtin("S2").unwrap();
    assert_eq!(
        s2.objects
            .iter()
            .filter(|o| o.kind == ObjectKind::Box && o.movable)
            .count(),
        3
    );
}

#[test]
fn task_carries_what_the_planner_may_know_and_nothing_more() {
    let s = Scenario::builtin("S1").unwrap();
    let t = s.task();
    assert_eq!(t.name, "S1");
    assert_eq!(t.goal_object, ObjectId::new("platform"));
    assert_eq!(t.area.len(), 4);
    assert_eq!(t.robot, s.robot);
    assert_eq!(t.max_primitives, 10);
    assert_eq!(t.instruction, s.instruction);
}

#[test]
fn describe_lists_every_object_and_the_hidden_truth() {
    let s = Scenario::builtin("S1").unwrap();
    let d = s.describe();
    for o in &s.objects {
        assert!(d.contains(o.id.as_str()), "{d}");
    }
    assert!(d.contains("blue_box") && d.contains("immovable"));
    assert!(
        d.contains("starts at (1.00, 3.60) facing 0 deg (east)"),
        "{d}"
    );
    assert!(
        d.contains("Goal: stand on top of `platform` (0.40 m high) within 10 primitives."),
        "{d}"
    );
}

#[test]
fn defaults_apply_when_fields_are_left_out() {
    let s = Scenario::from_toml_str(
        r#"
name = "tiny"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [4.0, 4.0]
[goal]
object = "p"
[robot]
start = { x = 0.5, y = 0.5 }
[[objects]]
id = "p"
kind = "platform"
colour = "white"
size_m = [1.0, 1.0, 0.4]
position_m = [3.0, 3.0]
[[objects]]
id = "b"
kind = "box"
colour = "red"
size_m = [0.6, 0.6, 0.18]
position_m = [1.5, 3.0]
"#,
        "tiny.toml",
    )
    .unwrap();
    assert_eq!(s.area.len(), 4, "the area defaults to the bounds");
    assert_eq!(s.robot, arbornav_core::RobotSpec::default());
    assert_eq!(s.start.yaw_rad, 0.0);
    assert_eq!(s.sensor_height_m, arbornav_sim::DEFAULT_SENSOR_HEIGHT_M);
    assert_eq!(s.perception, arbornav_sim::PerceptionConfig::default());
    assert_eq!(s.max_primitives, arbornav_sim::DEFAULT_MAX_PRIMITIVES);
    let b = s.object(&ObjectId::new("b")).unwrap();
    assert!(b.movable, "boxes default to movable");
    assert_eq!(b.mass_kg, arbornav_sim::DEFAULT_BOX_MASS_KG);
    assert!(!s.object(&ObjectId::new("p")).unwrap().movable);
}

#[test]
fn the_complete_example_in_the_docs_is_valid() {
    let doc = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenarios.md"),
    )
    .unwrap();
    let start = doc.find("## A complete example").unwrap();
    let block = &doc[start..];
    let open = block.find("```toml\n").unwrap() + "```toml\n".len();
    let close = open + block[open..].find("```").unwrap();
    let s = Scenario::from_toml_str(&block[open..close], "docs/scenarios.md").unwrap();
    assert_eq!(s.name, "demo");
    assert_eq!(s.objects.len(), 4);
    let r = arbornav_sim::reference_plan(&s);
    assert_eq!(
        r.plans.first().map(|p| p.len()),
        Some(3),
        "{:?}",
        r.plans.first().map(|p| p.key())
    );
}

/// `arbornav scenario show` prints this text: a change in wording or layout shows up in review.
#[test]
fn descriptions_of_the_builtins() {
    for name in builtin_names() {
        let s = Scenario::builtin(name).unwrap();
        insta::assert_snapshot!(format!("describe_{name}"), s.describe());
    }
}

#[test]
fn windows_line_endings_and_a_byte_order_mark_are_accepted() {
    let s1 = Scenario::builtin("S1").unwrap();
    let crlf = format!("\u{feff}{}", s1.source_text().replace('\n', "\r\n"));
    let s = Scenario::from_toml_str(&crlf, "s1-windows.toml").unwrap();
    assert_eq!(s.objects, s1.objects);
    assert_eq!(
        s.source_text(),
        crlf,
        "the source text is kept byte for byte"
    );
    // Line numbers still count from the first line.
    let bad = crlf.replace("fov_deg = 120.0", "fov_deg = 0.0");
    let e = Scenario::from_toml_str(&bad, "s1-windows.toml")
        .unwrap_err()
        .to_string();
    let line = s1
        .source_text()
        .lines()
        .position(|l| l.starts_with("fov_deg"))
        .unwrap()
        + 1;
    assert!(e.contains(&format!("line {line}: `robot.fov_deg`")), "{e}");
}
