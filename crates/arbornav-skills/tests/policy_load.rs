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
