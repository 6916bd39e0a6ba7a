//! The committed policies were trained on the simulator that runs them.
//!
//! Training writes the simulator's fingerprint (`arbornav_skills::simulator_fingerprint`: the interface
//! constants and the exact bits of a scripted rollout of every skill's training environment) into each
//! sidecar. When a change to the physics, the observations or the training scenes changes the fingerprint,
//! this test fails until the policies are retrained (`bash training/train_all.sh`, which also runs the
//! closed-loop check), or until the committed policies have been re-measured on the new simulator in
//! closed loop and that measurement is recorded as an override in `policies/simulator-override.json`
//! (docs/policies.md, "Simulator fingerprint").

use arbornav_core::SkillKind;
use arbornav_skills::simulator_fingerprint;
use std::path::PathBuf;

fn policies_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../policies")
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// The override, if any: per skill, the fingerprint of a simulator the committed policy was re-measured
/// on in closed loop.
fn overrides() -> serde_json::Map<String, serde_json::Value> {
    let path = policies_dir().join("simulator-override.json");
    if !path.exists() {
        return serde_json::Map::new();
    }
    let v = read_json(&path);
    let reason = v["reason"].as_str().unwrap_or("");
    let ours = v["closed_loop"]["ours"].as_object();
    assert!(
        !reason.trim().is_empty() && ours.is_some_and(|o| !o.is_empty()),
        "{} must give a reason and the closed-loop measurement (closed_loop.ours) on that simulator",
        path.display()
    );
    v["fingerprints"].as_object().cloned().unwrap_or_default()
}

#[test]
fn committed_policies_were_trained_on_the_current_simulator() {
    let overrides = overrides();
    for skill in SkillKind::ALL {
        let current = simulator_fingerprint(skill).expect("the fingerprint's rollout runs");
        let path = policies_dir().join(format!("{}.json", skill.as_str()));
        let sidecar = read_json(&path);
        let trained_on = sidecar["training"]["simulator_fingerprint"]
            .as_str()
            .unwrap_or("(none recorded)");
        let overridden = overrides.get(skill.as_str()).and_then(|v| v.as_str()) == Some(&current);
        assert!(
            trained_on == current || overridden,
            "{}: the committed policy was trained on simulator {trained_on}, but the simulator is now \
             {current}. A change to the physics, the observations or the training scenes changed what the \
             policy meets: retrain with `bash training/train_all.sh` (it checks the new policies in closed \
             loop), or re-measure the committed ones with `python training/closed_loop.py` and record the \
             measurement in policies/simulator-override.json (docs/policies.md)",
            skill.as_str()
        );
    }
}

#[test]
fn the_fingerprint_is_deterministic_and_per_skill() {
    let a = simulator_fingerprint(SkillKind::WalkTo).expect("rollout");
    assert_eq!(
        a,
        simulator_fingerprint(SkillKind::WalkTo).expect("rollout")
    );
    assert!(
        a.starts_with("sha256:") && a.len() == "sha256:".len() + 16,
        "{a}"
    );
    assert_ne!(
        a,
        simulator_fingerprint(SkillKind::PushTo).expect("rollout")
    );
}
