//! Loading policies: the committed ones load; a wrong shape or a corrupt file is a clear error naming the
//! file and the expected shape, never a panic.

use arbornav_core::SkillKind;
use arbornav_skills::{Policy, PolicySet, SkillError, SkillLayout};
use std::path::{Path, PathBuf};

fn committed() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../policies")
}

/// A scratch folder with copies of the committed files, edited by `edit`.
/// The folder is removed when the returned guard drops.
fn scratch(name: &str, edit: impl FnOnce(&Path)) -> tempfile::TempDir {
    let dir = tempfile::Builder::new()
        .prefix(&format!("arbornav-policy-{name}-"))
        .tempdir()
        .expect("scratch dir");
    for entry in std::fs::read_dir(committed()).expect("policies/") {
        let p = entry.expect("entry").path();
        if let Some(f) = p.file_name() {
            std::fs::copy(&p, dir.path().join(f)).expect("copy");
        }
    }
    edit(dir.path());
    dir
}

#[test]
fn the_committed_policies_load_and_act() {
    let set = PolicySet::load_dir(&committed()).expect("committed policies load");
    for skill in SkillKind::ALL {
        let p = set.get(skill);
        assert_eq!(p.obs_dim(), SkillLayout::of(skill).obs_dim());
        let a = p.act(&vec![0.1; p.obs_dim()]).expect("act");
        assert!(a.iter().all(|x| x.is_finite() && x.abs() <= 1.0));
        assert!(p.sidecar().evaluation.success_rate >= 0.9, "{skill:?}");
    }
}

/// The policies built into the binary are the committed files, byte for byte, and say where they are from.
#[test]
fn the_embedded_policies_are_the_committed_files() {
    let embedded = PolicySet::embedded().expect("embedded policies load");
    let files = PolicySet::load_dir(&committed()).expect("committed policies load");
    assert_eq!(
        embedded.source(),
        Path::new(arbornav_skills::EMBEDDED_POLICIES)
    );
    assert_eq!(files.source(), committed());
    for skill in SkillKind::ALL {
        assert_eq!(embedded.get(skill).digest(), files.get(skill).digest());
        assert_eq!(embedded.get(skill).sidecar(), files.get(skill).sidecar());
    }
}

#[test]
fn a_graph_of_the_wrong_input_size_names_the_file_and_the_shape() {
    // push_to's sidecar pointing at the walk_to graph: the graph takes [1, 24], push_to observes [1, 12].
    let dir = scratch("shape", |d| {
        let text = std::fs::read_to_string(d.join("push_to.json")).expect("sidecar");
        let text = text.replace("\"push_to.onnx\"", "\"walk_to.onnx\"");
        std::fs::write(d.join("push_to.json"), text).expect("write");
    });
    let e = Policy::load(dir.path(), SkillKind::PushTo).expect_err("wrong shape");
    let msg = e.to_string();
    let push = SkillLayout::of(SkillKind::PushTo).obs_dim();
    let walk = SkillLayout::of(SkillKind::WalkTo).obs_dim();
    assert!(msg.contains("walk_to.onnx"), "{msg}");
    assert!(msg.contains(&format!("[1, {push}]")), "{msg}");
    assert!(msg.contains(&format!("[1, {walk}]")), "{msg}");
    assert!(matches!(e, SkillError::Policy { .. }));
}

#[test]
fn a_sidecar_with_another_layout_is_refused() {
    let dir = scratch("layout", |d| {
        let text = std::fs::read_to_string(d.join("climb_onto.json")).expect("sidecar");
        std::fs::write(
            d.join("climb_onto.json"),
            text.replace("\"rise_m\"", "\"height_m\""),
        )
        .expect("write");
    });
    let msg = Policy::load(dir.path(), SkillKind::ClimbOnto)
        .expect_err("renamed observation")
        .to_string();
    assert!(
        msg.contains("climb_onto.json") && msg.contains("observation layout"),
        "{msg}"
    );
    assert!(msg.contains("[1, 9]"), "{msg}");
}

#[test]
fn corrupt_and_truncated_graphs_are_errors() {
    for (name, bytes) in [
        ("garbage", b"this is not an onnx file at all".to_vec()),
        ("truncated", {
            let b = std::fs::read(committed().join("walk_to.onnx")).expect("graph");
            b[..b.len() / 3].to_vec()
        }),
        ("empty", Vec::new()),
    ] {
        let dir = scratch(name, |d| {
            std::fs::write(d.join("walk_to.onnx"), &bytes).expect("write")
        });
        let msg = Policy::load(dir.path(), SkillKind::WalkTo)
            .expect_err("corrupt graph")
            .to_string();
        assert!(msg.contains("walk_to.onnx"), "{name}: {msg}");
    }
}

#[test]
fn a_missing_or_broken_sidecar_is_an_error() {
    let dir = scratch("sidecar", |d| {
        std::fs::write(d.join("push_to.json"), "{\"format\": 3").expect("write");
        std::fs::remove_file(d.join("climb_onto.json")).expect("remove");
    });
    let msg = Policy::load(dir.path(), SkillKind::PushTo)
        .expect_err("broken")
        .to_string();
    assert!(
        msg.contains("push_to.json") && msg.contains("not a policy sidecar"),
        "{msg}"
    );
    let msg = Policy::load(dir.path(), SkillKind::ClimbOnto)
        .expect_err("missing")
        .to_string();
    assert!(
        msg.contains("climb_onto.json") && msg.contains("cannot read"),
        "{msg}"
    );
    let msg = PolicySet::load_dir(dir.path())
        .expect_err("set")
        .to_string();
    assert!(msg.contains(".json"), "{msg}");
}

#[test]
fn acting_on_an_observation_of_the_wrong_length_is_an_error() {
    let set = PolicySet::load_dir(&committed()).expect("load");
    let msg = set
        .walk_to
        .act(&[0.0; 3])
        .expect_err("3 values")
        .to_string();
    assert!(msg.contains("3 values") && msg.contains("[1, 24]"), "{msg}");
}

/// Observations to compare actions on: 400 per skill, fixed, spread over ±3 in every value (beyond what
/// the skills observe, so that both sides of every nonlinearity are met).
fn observations(dim: usize) -> Vec<Vec<f32>> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5EED_2026);
    (0..400)
        .map(|_| (0..dim).map(|_| rng.random_range(-3.0f32..3.0)).collect())
        .collect()
}

/// The fixed-order interpreter computes what tract computes from the same file, to rounding.
#[test]
fn the_policies_act_as_tract_runs_their_graphs() {
    use tract_onnx::prelude::*;
    for skill in SkillKind::ALL {
        let path = committed().join(format!("{}.onnx", skill.as_str()));
        let policy = Policy::load(&committed(), skill).expect("load");
        let dim = policy.obs_dim();
        let plan = tract_onnx::onnx()
            .model_for_path(&path)
            .and_then(|m| m.with_input_fact(0, f32::fact([1, dim]).into()))
            .and_then(|m| m.into_optimized())
            .and_then(|m| m.into_runnable())
            .expect("tract loads the graph");
        let mut worst = 0.0f32;
        for obs in observations(dim) {
            let ours = policy.act(&obs).expect("act");
            let input = Tensor::from_shape(&[1, dim], &obs).expect("tensor");
            let out = plan.run(tvec!(input.into())).expect("tract runs");
            let theirs = out[0].to_plain_array_view::<f32>().expect("f32");
            for (a, b) in ours.iter().zip(theirs.iter()) {
                worst = worst.max((a - b.clamp(-1.0, 1.0)).abs());
            }
        }
        assert!(
            worst < 1e-5,
            "{skill:?}: actions differ from tract's by {worst}"
        );
    }
}

/// The exact bits of the committed policies' actions: the digest of 400 actions per skill. The
/// physics benchmarks depend on these bits, so they must be the same on every machine; tract's
/// CPU-chosen kernels were not (docs/robot.md). A change to how `graph.rs` orders its arithmetic
/// changes the digest, and with it the physics tables: refresh both together.
#[test]
fn the_policies_act_the_same_bits_on_every_cpu() {
    use sha2::{Digest, Sha256};
    let set = PolicySet::embedded().expect("embedded policies load");
    let mut digests = Vec::new();
    for skill in SkillKind::ALL {
        let policy = set.get(skill);
        let mut hash = Sha256::new();
        for obs in observations(policy.obs_dim()) {
            for a in policy.act(&obs).expect("act") {
                hash.update(a.to_bits().to_le_bytes());
            }
        }
        let hex: String = hash.finalize()[..8]
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        digests.push(format!("{}:{hex}", skill.as_str()));
    }
    assert_eq!(
        digests,
        [
            "walk_to:ff79faea650312ea",
            "push_to:9dc01dc6d9d21733",
            "climb_onto:6e06dd47a264a483"
        ]
    );
}
