//! The malformed-scenario corpus (`tests/malformed/*.toml` at the workspace root): every file is rejected
//! with an error naming the file, the field (with its line where the file tells) and the reason; nothing
//! panics, and mutated files never panic either.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_sim::{Scenario, ScenarioError};
use rand::{RngExt, SeedableRng};
use std::path::PathBuf;

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/malformed")
}

fn error_of(file: &str) -> ScenarioError {
    let path = corpus_dir().join(file);
    match Scenario::from_path(&path) {
        Ok(s) => panic!("{file} was accepted as scenario {}", s.name),
        Err(e) => e,
    }
}

/// Asserts that the message names the file, the field, the reason and (when given) the line.
fn check(file: &str, field: &str, reason: &str, line: Option<usize>) -> ScenarioError {
    let e = error_of(file);
    let msg = e.to_string();
    assert!(
        msg.contains(file),
        "{file}: message does not name the file:\n{msg}"
    );
    assert!(
        msg.contains(field),
        "{file}: message does not name the field `{field}`:\n{msg}"
    );
    assert!(
        msg.contains(reason),
        "{file}: message does not give the reason `{reason}`:\n{msg}"
    );
    if let Some(l) = line {
        let named = msg.contains(&format!("line {l}:")) || msg.contains(&format!(".toml:{l}:"));
        assert!(named, "{file}: message does not give line {l}:\n{msg}");
    }
    e
}

macro_rules! corpus {
    ($($test:ident: $file:literal => $field:literal, $reason:literal, $line:expr;)*) => {
        $(
            #[test]
            fn $test() {
                check($file, $field, $reason, $line);
            }
        )*
        const FILES: &[&str] = &[$($file),*];
    };
}

corpus! {
    syntax_error: "01-syntax-error.toml" => "colour", "invalid basic string", Some(18);
    unknown_field: "02-unknown-field.toml" => "color", "unknown field", Some(18);
    missing_field: "03-missing-field.toml" => "size_m", "missing field", Some(15);
    zero_size: "04-zero-size.toml" => "objects[0].size_m", "must be greater than 0", Some(19);
    negative_size: "05-negative-size.toml" => "objects[0].size_m", "must be greater than 0, got -0.18", Some(19);
    nan_size: "06-nan-size.toml" => "objects[0].size_m", "must be a finite number, got NaN", Some(19);
    infinite_size: "07-infinite-size.toml" => "objects[0].size_m", "must be a finite number, got inf", Some(19);
    object_outside_bounds: "08-object-outside-bounds.toml" => "objects[0].position_m", "outside the bounds", Some(20);
    overlapping_objects: "09-overlapping-objects.toml" => "objects[1].position_m", "`platform` overlaps `red_box`", Some(27);
    goal_not_platform: "10-goal-not-platform.toml" => "goal.object", "must be on top of a platform", Some(10);
    self_intersecting_area: "11-self-intersecting-area.toml" => "area", "self-intersecting", Some(5);
    duplicate_ids: "12-duplicate-ids.toml" => "objects[1].id", "duplicate id `red_box`", Some(23);
    empty_file: "13-empty.toml" => "name", "empty", None;
    binary_file: "14-binary.toml" => "byte 0", "not valid UTF-8", None;
    start_inside_object: "15-start-inside-object.toml" => "robot.start", "is inside `red_box`", Some(13);
    start_outside_area: "16-start-outside-area.toml" => "robot.start", "outside the feasible area", Some(15);
    area_too_few_points: "17-area-too-few-points.toml" => "area", "at least 3 points, got 2", Some(5);
    nan_position: "18-nan-position.toml" => "objects[0].position_m", "must be finite", Some(20);
    max_climb_zero: "19-max-climb-zero.toml" => "robot.max_climb_m", "must be greater than 0", Some(14);
    fov_out_of_range: "20-fov-out-of-range.toml" => "robot.fov_deg", "(0, 360]", Some(14);
    goal_unknown_object: "21-goal-unknown-object.toml" => "goal.object", "no object `podium`", Some(10);
    wrong_type: "22-wrong-type.toml" => "size_m", "invalid type: string", Some(19);
    movable_wall: "23-movable-wall.toml" => "objects[2].movable", "only boxes can be movable", Some(35);
    unknown_kind: "24-unknown-kind.toml" => "kind", "unknown variant `ramp`", Some(17);
    negative_mass: "25-negative-mass.toml" => "objects[0].mass_kg", "greater than 0, got -8", Some(21);
    fov_zero: "26-fov-zero.toml" => "robot.fov_deg", "(0, 360]", Some(14);
    several_problems: "27-several-problems.toml" => "robot.fov_deg", "got 361", Some(14);
    bounds_inverted: "28-bounds-inverted.toml" => "bounds", "`min` must be smaller than `max`", Some(5);
    world_too_large: "29-world-too-large.toml" => "bounds", "at most 100 m across", Some(5);
    unknown_colour: "30-unknown-colour.toml" => "objects[0].colour", "unknown colour `cyan` of `cyan_box`: use one of blue, red", Some(19);
}

#[test]
fn every_corpus_file_has_a_test() {
    let mut on_disk: Vec<String> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = FILES.iter().map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed);
    assert!(listed.len() >= 15);
}

#[test]
fn all_problems_are_reported_not_just_the_first() {
    let e = error_of("27-several-problems.toml");
    let fields: Vec<&str> = e.problems().iter().map(|p| p.field.as_str()).collect();
    assert_eq!(
        fields,
        ["robot.fov_deg", "objects[0].size_m", "goal.object"],
        "{e}"
    );
    assert!(e.problems().iter().all(|p| p.line.is_some()), "{e}");
}

#[test]
fn specific_error_kinds() {
    assert!(matches!(
        error_of("13-empty.toml"),
        ScenarioError::Empty { .. }
    ));
    assert!(matches!(
        error_of("14-binary.toml"),
        ScenarioError::NotText { .. }
    ));
    assert!(matches!(
        error_of("01-syntax-error.toml"),
        ScenarioError::Parse { .. }
    ));
    assert!(matches!(
        error_of("04-zero-size.toml"),
        ScenarioError::Invalid { .. }
    ));
    let missing = Scenario::from_path(&corpus_dir().join("no-such-file.toml")).unwrap_err();
    assert!(matches!(missing, ScenarioError::Io { .. }), "{missing}");
    assert!(missing.to_string().contains("no-such-file.toml"));
    let unknown = Scenario::builtin("S9").unwrap_err();
    assert!(unknown.to_string().contains("S1, S2, S3, S4"), "{unknown}");
}

#[test]
fn validate_reports_problems_of_an_edited_scenario() {
    let mut s = Scenario::builtin("S1").unwrap();
    assert!(s.validate().is_ok());
    s.robot.fov_deg = f64::NAN;
    s.objects[0].size_m.z = -1.0;
    let e = s.validate().unwrap_err();
    assert_eq!(e.problems().len(), 2, "{e}");
}

/// Byte flips, deletions and truncations of valid files are rejected or accepted, never a panic.
#[test]
fn mutated_files_never_panic() {
    let texts: Vec<String> = ["S1", "S2", "S3", "S4"]
        .iter()
        .map(|n| Scenario::builtin(n).unwrap().source_text().to_string())
        .collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let alphabet = b"[]{}=\",.-0123456789abcnanif \n#";
    for i in 0..600 {
        let mut bytes = texts[i % texts.len()].clone().into_bytes();
        for _ in 0..rng.random_range(1..6usize) {
            if bytes.is_empty() {
                break;
            }
            let at = rng.random_range(0..bytes.len());
            match rng.random_range(0..4u32) {
                0 => bytes[at] = alphabet[rng.random_range(0..alphabet.len())],
                1 => {
                    bytes.remove(at);
                }
                2 => bytes.truncate(at),
                _ => bytes[at] = rng.random::<u8>(),
            }
        }
        let _ = Scenario::from_bytes(&bytes, "mutated.toml");
    }
}

/// Issue 11 class 7: a colour outside the known names was drawn grey without a word. Now an unknown name is
/// an error (above, `30-unknown-colour.toml`) and a `#rrggbb` triplet is drawn as written.
#[test]
fn hex_colours_are_accepted_and_drawn_as_written() {
    let text = std::fs::read_to_string(corpus_dir().join("30-unknown-colour.toml"))
        .unwrap()
        .replace("colour = \"cyan\"", "colour = \"#00FFff\"");
    let s = Scenario::from_toml_str(&text, "hex.toml").unwrap();
    let cyan = s
        .objects
        .iter()
        .find(|o| o.id.as_str() == "cyan_box")
        .unwrap();
    assert_eq!(arbornav_core::colour_rgb(&cyan.colour), [0.0, 1.0, 1.0]);
    for bad in ["#00ffff0", "#0ff", "#gg0000", "teal"] {
        let t = text.replace("#00FFff", bad);
        let e = Scenario::from_toml_str(&t, "bad.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown colour") && e.contains("#rrggbb"),
            "{bad}: {e}"
        );
    }
}
