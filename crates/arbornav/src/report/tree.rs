//! The primitive tree as an SVG tree: each node's primitive in words, r and Q, its status (executed, failed,
//! pruned, pending), the node the robot is at, and the selected skeleton highlighted.

use super::svg::{esc, num, truncate};
use arbornav_core::{Primitive, Target};
use arbornav_planner::{NodeStatus, TreeSnapshot};
use arbornav_trace::NodeId;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

const NODE_W: f64 = 158.0;
const NODE_H: f64 = 34.0;
const GAP_X: f64 = 10.0;
const GAP_Y: f64 = 26.0;
const PAD: f64 = 6.0;

/// A primitive in words: "walk beside the platform (west)", "push brown_box to (4.20, 5.00)", "climb onto blue_box".
pub fn primitive_words(p: &Primitive) -> String {
    let target = |t: &Target| match t {
        Target::Point { x, y } => format!("({x:.2}, {y:.2})"),
        Target::Beside { object, side } => format!("{side} of {object}"),
    };
    match p {
        Primitive::WalkTo { target: t } => format!("walk to {}", target(t)),
        Primitive::PushTo { object, target: t } => format!("push {object} to {}", target(t)),
        Primitive::ClimbOnto { object } => format!("climb onto {object}"),
    }
}

fn status_name(s: NodeStatus) -> &'static str {
    match s {
        NodeStatus::Pending => "pending",
        NodeStatus::Executed => "executed",
        NodeStatus::Failed => "failed",
        NodeStatus::Pruned => "pruned",
    }
}

/// Renders one tree snapshot. `id` is the root element's id (may be empty).
pub fn render_tree(tree: &TreeSnapshot, id: &str, caption: &str) -> String {
    // Children in id order; nodes whose parent is unknown hang under a synthetic root so nothing is lost.
    let known: BTreeSet<NodeId> = tree.nodes.iter().map(|n| n.id).collect();
    let mut children: BTreeMap<Option<NodeId>, Vec<NodeId>> = BTreeMap::new();
    for n in &tree.nodes {
        let parent = n.parent.filter(|p| known.contains(p) && *p != n.id);
        children.entry(parent).or_default().push(n.id);
    }
    for list in children.values_mut() {
        list.sort();
        list.dedup();
    }
    let nodes: BTreeMap<NodeId, &arbornav_planner::NodeSnapshot> =
        tree.nodes.iter().map(|n| (n.id, n)).collect();
    let selected: BTreeSet<NodeId> = tree.selected.iter().copied().collect();

    // Tidy-ish layout: leaves take consecutive columns in depth-first order, a parent sits over its children.
    let mut pos: BTreeMap<NodeId, (f64, usize)> = BTreeMap::new();
    let mut next_col = 0.0;
    let mut max_depth = 0;
    let mut visited: BTreeSet<NodeId> = BTreeSet::new();
    // Iterative post-order, so that a deep or cyclic input cannot overflow the stack.
    let roots = children.get(&None).cloned().unwrap_or_default();
    for root in roots {
        let mut stack: Vec<(NodeId, usize, bool)> = vec![(root, 0, false)];
        while let Some((n, depth, expanded)) = stack.pop() {
            if expanded {
                let kids: Vec<f64> = children
                    .get(&Some(n))
                    .map(|k| k.iter().filter_map(|c| pos.get(c).map(|p| p.0)).collect())
                    .unwrap_or_default();
                let x = match (kids.first(), kids.last()) {
                    (Some(a), Some(b)) => (a + b) / 2.0,
                    _ => {
                        let x = next_col;
                        next_col += 1.0;
                        x
                    }
                };
                pos.insert(n, (x, depth));
                max_depth = max_depth.max(depth);
                continue;
            }
            if !visited.insert(n) {
                continue;
            }
            stack.push((n, depth, true));
            if let Some(kids) = children.get(&Some(n)) {
                for k in kids.iter().rev() {
                    if !visited.contains(k) {
                        stack.push((*k, depth + 1, false));
                    }
                }
            }
        }
    }
    let cols = next_col.max(1.0);
    let width = PAD * 2.0 + cols * NODE_W + (cols - 1.0) * GAP_X;
    let height = PAD * 2.0 + (max_depth as f64 + 1.0) * (NODE_H + GAP_Y) - GAP_Y + 16.0;
    let px = |n: &NodeId| {
        pos.get(n).map(|(c, d)| {
            (
                PAD + c * (NODE_W + GAP_X),
                PAD + 16.0 + *d as f64 * (NODE_H + GAP_Y),
            )
        })
    };

    let mut s = String::new();
    let id_attr = if id.is_empty() {
        String::new()
    } else {
        format!(" id=\"{}\"", esc(id))
    };
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\"{id_attr} class=\"tree\" viewBox=\"0 0 {} {}\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"10\">",
        num(width),
        num(height),
        num(width),
        num(height)
    );
    s.push_str(
        "<style>.e{fill:none;stroke:#999;stroke-width:1.2}.e.s{stroke:#1f5fd6;stroke-width:3}\
         .n rect{stroke:#666;stroke-width:1;fill:#fff}.n.executed rect{fill:#d7f0d4;stroke:#2e7d32}\
         .n.failed rect{fill:#f8d3d0;stroke:#c62828}.n.pruned rect{fill:#eee;stroke:#aaa;stroke-dasharray:3 2}\
         .n.pruned text{fill:#999}.n.s rect{stroke:#1f5fd6;stroke-width:2.6}.n.cur rect{stroke:#000;stroke-width:2.6}\
         .n .q{font-size:9px;fill:#444}.cap{font-size:11px;fill:#333}</style>",
    );
    let _ = write!(
        s,
        "<text class=\"cap\" x=\"{}\" y=\"12\">{}</text>",
        num(PAD),
        esc(caption)
    );
    // Edges first.
    for n in &tree.nodes {
        let (Some(parent), Some((x, y))) = (n.parent, px(&n.id)) else {
            continue;
        };
        let Some((px0, py0)) = px(&parent) else {
            continue;
        };
        let (x0, y0) = (px0 + NODE_W / 2.0, py0 + NODE_H);
        let (x1, y1) = (x + NODE_W / 2.0, y);
        let ym = (y0 + y1) / 2.0;
        let on_skeleton =
            selected.contains(&n.id) && (selected.contains(&parent) || parent == tree.current);
        let _ = write!(
            s,
            "<path class=\"e{}\" d=\"M{} {}C{} {} {} {} {} {}\"/>",
            if on_skeleton { " s" } else { "" },
            num(x0),
            num(y0),
            num(x0),
            num(ym),
            num(x1),
            num(ym),
            num(x1),
            num(y1)
        );
    }
    for (nid, n) in &nodes {
        let Some((x, y)) = px(nid) else {
            continue;
        };
        let words = match &n.primitive {
            Some(p) => primitive_words(p),
            None => "start (root)".to_string(),
        };
        let mut class = format!("n {}", status_name(n.status));
        if selected.contains(nid) {
            class.push_str(" s");
        }
        if *nid == tree.current {
            class.push_str(" cur");
        }
        let mut flags = Vec::new();
        if n.terminal {
            flags.push("reaches goal");
        }
        if !n.executable {
            flags.push("judged not executable");
        }
        if selected.contains(nid) {
            flags.push("selected");
        }
        if *nid == tree.current {
            flags.push("robot is here");
        }
        let _ = write!(
            s,
            "<g class=\"{class}\" transform=\"translate({},{})\"><title>{} {}: {} (r {:.3}, Q {:.3}){}{}</title>\
             <rect width=\"{}\" height=\"{}\" rx=\"4\"/><text x=\"5\" y=\"13\">{}</text>\
             <text class=\"q\" x=\"5\" y=\"27\">{} · r {:.2} · Q {:.2}{}</text></g>",
            num(x),
            num(y),
            nid,
            status_name(n.status),
            esc(&words),
            n.r,
            n.q,
            if flags.is_empty() { "" } else { "; " },
            esc(&flags.join(", ")),
            num(NODE_W),
            num(NODE_H),
            esc(&truncate(&words, 27)),
            nid,
            n.r,
            n.q,
            if n.terminal { " · goal" } else { "" }
        );
    }
    s.push_str("</svg>");
    s
}
