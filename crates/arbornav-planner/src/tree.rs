//! The primitive tree of §3.1: K proposed plans merged along identical prefixes, rewards from the evaluator,
//! the backup of eq. (1), greedy skeleton selection, and pruning.
//!
//! The tree knows nothing about language models or environments; it is pure data and arithmetic, so that
//! every rule can be checked by hand-computed tests.

use crate::PlannerError;
use arbornav_core::{ObjectId, Primitive};
use arbornav_trace::NodeId;
use arbornav_trace::{NodeSnapshot, NodeStatus, TreeSnapshot};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How the cumulative reward of a node combines its children's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Aggregator {
    /// `Q(n) = r(n) + γ Σ_children Q(c)`, exactly eq. (1) of the paper. A prefix shared by several proposed
    /// plans collects the value of all of them, so the tree favours actions many proposals agree on.
    #[default]
    Sum,
    /// `Q(n) = r(n) + γ max_children Q(c)`: the value of the best continuation only (a Bellman backup), so a
    /// prefix is worth what its best plan is worth, however many alternatives hang below it.
    Max,
}

impl Aggregator {
    pub fn as_str(self) -> &'static str {
        match self {
            Aggregator::Sum => "sum",
            Aggregator::Max => "max",
        }
    }
}

impl std::str::FromStr for Aggregator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "sum" => Ok(Aggregator::Sum),
            "max" => Ok(Aggregator::Max),
            _ => Err(format!("unknown aggregator `{s}` (expected sum or max)")),
        }
    }
}

/// The numbers of the backup:
/// `Q(n) = min(r(n), max_reward) − step_cost + bonus(n) + γ · agg_{live children c} Q(c)`.
///
/// [`BackupParams::paper`] is eq. (1) exactly (`max_reward` 1, `step_cost` 0). The default does not reward
/// length: ratings count only as costs (`max_reward` 0: the evaluator of prompts v2 is asked for r in
/// [-1, 0], and a positive rating is read as 0) and every node costs `step_cost`, so of two plans that
/// reach the goal the shorter and surer one is worth more, whatever scale a model rates on. Under eq. (1)
/// with ratings of +0.3 a 7-node chain backs up to about 2.1 and a 3-node chain to about 1.6; under the
/// default, with any ratings, the 3-node chain is worth more.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BackupParams {
    /// Discount factor γ of eq. (1), in [0, 1].
    pub gamma: f64,
    pub aggregator: Aggregator,
    /// Added to the reward of a live leaf whose plan reaches the goal (the paper's terminal reward).
    pub terminal_bonus: f64,
    /// Subtracted from every live node's reward (0 in eq. (1)).
    #[serde(default)]
    pub step_cost: f64,
    /// Ratings above this count as this (1 in eq. (1): no cap).
    #[serde(default = "one")]
    pub max_reward: f64,
    /// What follows a live leaf whose plan does not reach the goal (a plan that explores or clears the
    /// way; eq. (1): nothing).
    #[serde(default)]
    pub open_end: OpenEnd,
}

/// How the backup values what comes after a plan that ends without reaching the goal (an exploring or
/// clearing plan). Such a plan reaches no terminal bonus, so under eq. (1) it is worth only its own nodes:
/// with ratings as costs, a one-step walk (about −0.15) then outranks any goal plan whose ratings add up to
/// more than its bonus is worth after discounting (a three-step plan rated −0.35, −0.1, −0.55 is worth
/// −0.35), and the robot goes looking instead of pushing on. A capable model's evaluator rated exactly so.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenEnd {
    /// Nothing follows it (eq. (1) as written).
    #[default]
    Nothing,
    /// The best goal-reaching plan the robot could start now follows it: what exploring first does, if it
    /// shows nothing better, is delay that plan by its own steps. So an open plan wins only where the goal
    /// plans are worth less than it costs to wait for them (or where there is none).
    BestPlan,
}

fn one() -> f64 {
    1.0
}

impl Default for BackupParams {
    fn default() -> Self {
        Self {
            gamma: 0.9,
            aggregator: Aggregator::Sum,
            terminal_bonus: 1.0,
            step_cost: 0.1,
            max_reward: 0.0,
            open_end: OpenEnd::BestPlan,
        }
    }
}

impl BackupParams {
    /// Eq. (1) of the paper as written: `Q(n) = r(n) + γ Σ Q(c)`, ratings in [-1, 1], no step cost.
    pub fn paper() -> Self {
        Self {
            step_cost: 0.0,
            max_reward: 1.0,
            open_end: OpenEnd::Nothing,
            ..Self::default()
        }
    }

    /// Whether ratings are costs (r ≤ 0), as the evaluator of prompts v2 is then asked for.
    pub fn rates_costs(&self) -> bool {
        self.max_reward <= 0.0
    }
}

/// One node: a primitive, with its evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TreeNode {
    pub id: NodeId,
    pub parent: Option<NodeId>,
    /// Children in creation order (dead ones included).
    pub children: Vec<NodeId>,
    /// `None` for the root.
    pub primitive: Option<Primitive>,
    /// The normal form key of the primitive ([`Primitive::key`]); empty for the root.
    pub key: String,
    pub status: NodeStatus,
    /// Immediate reward r(n) from the evaluator (0 until evaluated).
    pub r: f64,
    /// Cumulative reward Q(n) after the last backup.
    pub q: f64,
    /// Whether the evaluator judged it executable (true until judged otherwise).
    pub executable: bool,
    /// Whether the evaluator has rated it.
    pub evaluated: bool,
    /// Whether the plan through this node reaches the goal here (set by the last backup).
    pub terminal: bool,
}

impl TreeNode {
    /// Pending or executed: part of the tree that still counts.
    pub fn is_live(&self) -> bool {
        matches!(self.status, NodeStatus::Pending | NodeStatus::Executed)
    }
}

/// What merging one plan did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeReport {
    /// Nodes created, in order.
    pub created: Vec<NodeId>,
    /// The node the plan's last primitive ended at (new or merged), `None` if the plan was cut short.
    pub leaf: Option<NodeId>,
    /// Why the plan was cut short, if it was (it repeated a failed primitive).
    pub cut: Option<String>,
}

/// The primitive tree of one episode.
///
/// Node ids are never reused, so an id that a language model saw in a prompt still means the same node
/// when its answer comes back. Pruned and failed nodes stay in the tree (as history, visible in snapshots)
/// but never count in a backup and are never selected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveTree {
    nodes: BTreeMap<NodeId, TreeNode>,
    next_id: u32,
    current: NodeId,
    goal: ObjectId,
}

impl PrimitiveTree {
    /// The root id: the state the tree was grown from.
    pub const ROOT: NodeId = NodeId(0);

    /// A tree with only a root (counted as executed: it is where the robot is). `goal` is the object whose
    /// top is the goal; a leaf climbing onto it reaches the goal.
    pub fn new(goal: ObjectId) -> Self {
        let root = TreeNode {
            id: Self::ROOT,
            parent: None,
            children: Vec::new(),
            primitive: None,
            key: String::new(),
            status: NodeStatus::Executed,
            r: 0.0,
            q: 0.0,
            executable: true,
            evaluated: true,
            terminal: false,
        };
        Self {
            nodes: BTreeMap::from([(Self::ROOT, root)]),
            next_id: 1,
            current: Self::ROOT,
            goal,
        }
    }

    pub fn goal(&self) -> &ObjectId {
        &self.goal
    }

    /// The node the robot is at: the last executed one, or the root.
    pub fn current(&self) -> NodeId {
        self.current
    }

    pub fn node(&self, id: NodeId) -> Option<&TreeNode> {
        self.nodes.get(&id)
    }

    /// Every node, sorted by id.
    pub fn nodes(&self) -> impl Iterator<Item = &TreeNode> {
        self.nodes.values()
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn get(&self, id: NodeId) -> Result<&TreeNode, PlannerError> {
        self.nodes.get(&id).ok_or(PlannerError::UnknownNode(id))
    }

    fn get_mut(&mut self, id: NodeId) -> Result<&mut TreeNode, PlannerError> {
        self.nodes.get_mut(&id).ok_or(PlannerError::UnknownNode(id))
    }

    /// Whether `id` is `ancestor` or lies below it.
    pub fn is_descendant_or_self(&self, id: NodeId, ancestor: NodeId) -> bool {
        let mut at = Some(id);
        while let Some(n) = at {
            if n == ancestor {
                return true;
            }
            at = self.nodes.get(&n).and_then(|node| node.parent);
        }
        false
    }

    /// Whether `id` is a pending node below the current one: what a planner may still edit or execute.
    pub fn is_editable(&self, id: NodeId) -> bool {
        id != self.current
            && self
                .nodes
                .get(&id)
                .is_some_and(|n| n.status == NodeStatus::Pending)
            && self.is_descendant_or_self(id, self.current)
    }

    /// The primitives from the current node (exclusive) down to `id` (inclusive); empty for the current node.
    pub fn path_from_current(&self, id: NodeId) -> Result<Vec<&Primitive>, PlannerError> {
        let mut path = Vec::new();
        let mut at = id;
        while at != self.current {
            let node = self.get(at)?;
            match (&node.primitive, node.parent) {
                (Some(p), Some(parent)) => {
                    path.push(p);
                    at = parent;
                }
                _ => return Err(PlannerError::NotBelowCurrent(id)),
            }
        }
        path.reverse();
        Ok(path)
    }

    /// Merges one plan below `parent`, sharing every node of an identical prefix (identity by
    /// [`Primitive::key`]). A primitive that already failed from the same node cuts the plan there: the
    /// perfect controller would fail it again. A pruned equal node is not revived; a fresh node is made,
    /// to be evaluated again.
    pub fn merge_plan(
        &mut self,
        parent: NodeId,
        plan: &[Primitive],
    ) -> Result<MergeReport, PlannerError> {
        self.get(parent)?;
        let mut report = MergeReport::default();
        let mut at = parent;
        for primitive in plan {
            let key = primitive.key();
            let existing = self
                .get(at)?
                .children
                .iter()
                .filter_map(|c| self.nodes.get(c))
                .find(|c| {
                    c.key == key
                        && matches!(
                            c.status,
                            NodeStatus::Pending | NodeStatus::Executed | NodeStatus::Failed
                        )
                });
            match existing {
                Some(node) if node.status == NodeStatus::Failed => {
                    report.cut = Some(format!("{} already failed as node {}", primitive, node.id));
                    return Ok(report);
                }
                Some(node) => at = node.id,
                None => {
                    let id = NodeId(self.next_id);
                    self.next_id += 1;
                    self.nodes.insert(
                        id,
                        TreeNode {
                            id,
                            parent: Some(at),
                            children: Vec::new(),
                            primitive: Some(primitive.normalized()),
                            key,
                            status: NodeStatus::Pending,
                            r: 0.0,
                            q: 0.0,
                            executable: true,
                            evaluated: false,
                            terminal: false,
                        },
                    );
                    self.get_mut(at)?.children.push(id);
                    report.created.push(id);
                    at = id;
                }
            }
        }
        report.leaf = (!plan.is_empty()).then_some(at);
        Ok(report)
    }

    /// Merges several plans below `parent`; returns every created node in creation order.
    pub fn merge_plans(
        &mut self,
        parent: NodeId,
        plans: &[Vec<Primitive>],
    ) -> Result<Vec<MergeReport>, PlannerError> {
        plans.iter().map(|p| self.merge_plan(parent, p)).collect()
    }

    /// Records the evaluator's judgement of a node. A non-executable node is pruned with its descendants
    /// (§3.1: "the subsequent nodes including this node will be deleted").
    pub fn set_evaluation(
        &mut self,
        id: NodeId,
        r: f64,
        executable: bool,
    ) -> Result<(), PlannerError> {
        if !r.is_finite() {
            return Err(PlannerError::NonFiniteReward(id));
        }
        let node = self.get_mut(id)?;
        node.r = r;
        node.executable = executable;
        node.evaluated = true;
        if !executable && node.status == NodeStatus::Pending {
            self.prune(id)?;
        }
        Ok(())
    }

    /// Pending nodes below the current one that have not been evaluated yet, sorted by id.
    pub fn unevaluated(&self) -> Vec<NodeId> {
        self.nodes
            .values()
            .filter(|n| {
                !n.evaluated
                    && n.status == NodeStatus::Pending
                    && self.is_descendant_or_self(n.id, self.current)
            })
            .map(|n| n.id)
            .collect()
    }

    /// Prunes a pending node with all its descendants; returns how many nodes changed status. Executed nodes
    /// (the history) and the current node cannot be pruned.
    pub fn prune(&mut self, id: NodeId) -> Result<usize, PlannerError> {
        let status = self.get(id)?.status;
        if status == NodeStatus::Executed {
            return Err(PlannerError::NotPrunable(id));
        }
        Ok(self.kill_subtree(id, None))
    }

    /// Marks a pending node as failed (its descendants are pruned); the robot stays at its parent.
    pub fn mark_failed(&mut self, id: NodeId) -> Result<(), PlannerError> {
        if self.get(id)?.status != NodeStatus::Pending {
            return Err(PlannerError::NotPending(id));
        }
        self.kill_subtree(id, Some(NodeStatus::Failed));
        Ok(())
    }

    /// Marks a pending child of the current node as executed and makes it the current node.
    pub fn mark_executed(&mut self, id: NodeId) -> Result<(), PlannerError> {
        let node = self.get(id)?;
        if node.status != NodeStatus::Pending {
            return Err(PlannerError::NotPending(id));
        }
        if node.parent != Some(self.current) {
            return Err(PlannerError::NotBelowCurrent(id));
        }
        self.get_mut(id)?.status = NodeStatus::Executed;
        self.current = id;
        Ok(())
    }

    /// Sets `id` to `first` (or pruned) and every live descendant to pruned; returns how many changed.
    fn kill_subtree(&mut self, id: NodeId, first: Option<NodeStatus>) -> usize {
        let mut changed = 0;
        let mut stack = vec![(id, first.unwrap_or(NodeStatus::Pruned))];
        while let Some((n, status)) = stack.pop() {
            if let Some(node) = self.nodes.get_mut(&n) {
                if node.is_live() && node.status != status {
                    node.status = status;
                    changed += 1;
                }
                stack.extend(node.children.iter().map(|c| (*c, NodeStatus::Pruned)));
            }
        }
        changed
    }

    /// Prunes every pending node below the current one (the single-plan methods' "new plan").
    pub fn prune_pending(&mut self) -> usize {
        let children = self
            .nodes
            .get(&self.current)
            .map(|n| n.children.clone())
            .unwrap_or_default();
        children
            .into_iter()
            .map(|c| {
                if self
                    .nodes
                    .get(&c)
                    .is_some_and(|n| n.status == NodeStatus::Pending)
                {
                    self.kill_subtree(c, None)
                } else {
                    0
                }
            })
            .sum()
    }

    fn live_children(&self, id: NodeId) -> impl Iterator<Item = &TreeNode> {
        self.nodes
            .get(&id)
            .into_iter()
            .flat_map(|n| n.children.iter())
            .filter_map(|c| self.nodes.get(c))
            .filter(|c| c.is_live())
    }

    /// Whether a node's plan reaches the goal here: it climbs onto the goal object and nothing live follows.
    fn reaches_goal(&self, node: &TreeNode) -> bool {
        matches!(&node.primitive, Some(Primitive::ClimbOnto { object }) if *object == self.goal)
            && self.live_children(node.id).next().is_none()
    }

    /// Recomputes `terminal` and Q for every live node (eq. (1), or the max variant), bottom-up. Dead nodes
    /// keep the Q they had when they died. Idempotent: a second backup changes nothing.
    pub fn backup(&mut self, params: &BackupParams) {
        self.backup_after_open_ends(params, 0.0);
        if params.open_end == OpenEnd::BestPlan
            && let Some(best) = self.best_goal_plan_q()
        {
            self.backup_after_open_ends(params, best);
        }
    }

    /// The highest Q among the pending children of the current node whose subtree reaches the goal.
    fn best_goal_plan_q(&self) -> Option<f64> {
        self.live_children(self.current)
            .filter(|c| c.status == NodeStatus::Pending && self.subtree_reaches_goal(c.id))
            .map(|c| c.q)
            .fold(None, |m: Option<f64>, q| Some(m.map_or(q, |m| m.max(q))))
    }

    /// Whether a live node of the subtree of `id` reaches the goal (see [`Self::reaches_goal`]).
    fn subtree_reaches_goal(&self, id: NodeId) -> bool {
        let mut stack = vec![id];
        while let Some(n) = stack.pop() {
            if let Some(node) = self.nodes.get(&n)
                && self.reaches_goal(node)
            {
                return true;
            }
            stack.extend(self.live_children(n).map(|c| c.id));
        }
        false
    }

    /// [`Self::backup`] with `after_open` as the value that follows every live leaf not reaching the goal.
    fn backup_after_open_ends(&mut self, params: &BackupParams, after_open: f64) {
        // Post-order by an explicit stack: trees are shallow, but an LLM may answer with long plans.
        let mut order = Vec::with_capacity(self.nodes.len());
        let mut stack = vec![Self::ROOT];
        while let Some(n) = stack.pop() {
            order.push(n);
            stack.extend(self.live_children(n).map(|c| c.id));
        }
        for id in order.into_iter().rev() {
            let Some(node) = self.nodes.get(&id) else {
                continue;
            };
            let terminal = self.reaches_goal(node);
            let open = !terminal && id != Self::ROOT && self.live_children(id).next().is_none();
            let qs = self.live_children(id).map(|c| c.q);
            let continuation = match params.aggregator {
                Aggregator::Sum => qs.sum::<f64>(),
                Aggregator::Max => qs
                    .fold(None, |m: Option<f64>, q| Some(m.map_or(q, |m| m.max(q))))
                    .unwrap_or(0.0),
            };
            let continuation = if open { after_open } else { continuation };
            let bonus = if terminal { params.terminal_bonus } else { 0.0 };
            if let Some(node) = self.nodes.get_mut(&id) {
                node.terminal = terminal;
                node.q = node.r.min(params.max_reward) - params.step_cost
                    + bonus
                    + params.gamma * continuation;
            }
        }
    }

    /// The skeleton: from the current node, repeatedly the pending child of maximal Q (ties go to the
    /// smaller id, i.e. the earlier proposal), down to a leaf. Empty if the current node has no pending child.
    pub fn select(&self) -> Vec<NodeId> {
        let mut skeleton = Vec::new();
        let mut at = self.current;
        loop {
            let best = self
                .live_children(at)
                .filter(|c| c.status == NodeStatus::Pending)
                .fold(None, |best: Option<&TreeNode>, c| match best {
                    Some(b) if b.q >= c.q => Some(b),
                    _ => Some(c),
                });
            match best {
                Some(c) => {
                    skeleton.push(c.id);
                    at = c.id;
                }
                None => return skeleton,
            }
        }
    }

    /// Pending nodes below the current one, sorted by id.
    pub fn pending(&self) -> Vec<&TreeNode> {
        self.nodes
            .values()
            .filter(|n| {
                n.status == NodeStatus::Pending && self.is_descendant_or_self(n.id, self.current)
            })
            .collect()
    }

    /// A serializable picture of the tree for recording.
    pub fn snapshot(&self, reason: impl Into<String>) -> TreeSnapshot {
        TreeSnapshot {
            nodes: self
                .nodes
                .values()
                .map(|n| NodeSnapshot {
                    id: n.id,
                    parent: n.parent,
                    primitive: n.primitive.clone(),
                    status: n.status,
                    r: n.r,
                    q: n.q,
                    executable: n.executable,
                    terminal: n.terminal,
                })
                .collect(),
            current: self.current,
            selected: self.select(),
            reason: reason.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arbornav_core::{Side, Target};

    fn push(obj: &str) -> Primitive {
        Primitive::push_to(obj, Target::beside("platform", Side::West))
    }
    fn walk(obj: &str) -> Primitive {
        Primitive::walk_to(Target::beside(obj, Side::West))
    }
    fn climb(obj: &str) -> Primitive {
        Primitive::climb_onto(obj)
    }
    fn plan(obj: &str) -> Vec<Primitive> {
        vec![push(obj), walk(obj), climb(obj), climb("platform")]
    }
    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn merging_shares_identical_prefixes() {
        let mut t = PrimitiveTree::new("platform".into());
        let mut a = plan("blue_box");
        let mut b = plan("blue_box");
        // differ only in the last-but-one step
        a[2] = climb("blue_box");
        b[2] = Primitive::walk_to(Target::point(1.01, 2.0));
        let r = t
            .merge_plans(PrimitiveTree::ROOT, &[a, b, plan("red_box")])
            .unwrap();
        assert_eq!(r[0].created.len(), 4);
        assert_eq!(r[1].created.len(), 2, "push and walk are shared");
        assert_eq!(r[2].created.len(), 4);
        assert_eq!(t.len(), 1 + 4 + 2 + 4);
        // points merge on the 5 cm grid
        let again = t.merge_plan(PrimitiveTree::ROOT, &{
            let mut c = plan("blue_box");
            c[2] = Primitive::walk_to(Target::point(0.99, 2.02));
            c
        });
        assert!(again.unwrap().created.is_empty());
        assert_eq!(t.node(PrimitiveTree::ROOT).unwrap().children.len(), 2);
    }

    /// Tree: root → a(1) → {b(2) → c(3, climb platform), d(4, climb platform)}, and root → e(5, climb platform).
    fn small_tree() -> PrimitiveTree {
        let mut t = PrimitiveTree::new("platform".into());
        t.merge_plan(
            PrimitiveTree::ROOT,
            &[push("red_box"), walk("red_box"), climb("platform")],
        )
        .unwrap();
        t.merge_plan(PrimitiveTree::ROOT, &[push("red_box"), climb("platform")])
            .unwrap();
        t.merge_plan(PrimitiveTree::ROOT, &[climb("platform")])
            .unwrap();
        for (id, r) in [(1, -0.4), (2, -0.1), (3, -0.2), (4, -0.3), (5, -0.5)] {
            t.set_evaluation(NodeId(id), r, true).unwrap();
        }
        t
    }

    /// The first choice of a capable model's tree in S1: a push-and-climb plan it rated −0.35, −0.1,
    /// −0.55 (the last climb at the limit on a far estimate) beside a look it rated −0.05. Under eq. (1)'s
    /// nothing-after-an-open-plan the look is worth −0.15 and the goal plan −0.35, so the robot looked;
    /// with the best goal plan after the look, the look is worth −0.15 + 0.9 · (−0.35) and the plan runs.
    /// Where no plan reaches the goal, the look is valued as before and chosen.
    #[test]
    fn an_open_plan_is_worth_what_it_delays() {
        let mut t = PrimitiveTree::new("platform".into());
        t.merge_plan(
            PrimitiveTree::ROOT,
            &[push("blue_box"), climb("blue_box"), climb("platform")],
        )
        .unwrap();
        t.merge_plan(PrimitiveTree::ROOT, &[walk("red_box")])
            .unwrap();
        for (id, r) in [(1, -0.35), (2, -0.1), (3, -0.55), (4, -0.05)] {
            t.set_evaluation(NodeId(id), r, true).unwrap();
        }
        let nothing = BackupParams {
            open_end: OpenEnd::Nothing,
            ..BackupParams::default()
        };
        t.backup(&nothing);
        let q = |t: &PrimitiveTree, i| t.node(NodeId(i)).unwrap().q;
        assert!(close(q(&t, 4), -0.15));
        assert!(close(
            q(&t, 1),
            -0.35 - 0.1 + 0.9 * (-0.2 + 0.9 * (-0.65 + 1.0))
        ));
        assert_eq!(t.select(), vec![NodeId(4)]);
        t.backup(&BackupParams::default());
        assert!(close(q(&t, 4), -0.15 + 0.9 * q(&t, 1)));
        assert_eq!(t.select(), vec![NodeId(1), NodeId(2), NodeId(3)]);
        // idempotent
        let before: Vec<f64> = (1..=4).map(|i| q(&t, i)).collect();
        t.backup(&BackupParams::default());
        assert_eq!(before, (1..=4).map(|i| q(&t, i)).collect::<Vec<_>>());
        // no goal plan: the look is worth its own node only
        t.prune(NodeId(1)).unwrap();
        t.backup(&BackupParams::default());
        assert!(close(q(&t, 4), -0.15));
        assert_eq!(t.select(), vec![NodeId(4)]);
    }

    #[test]
    fn backup_sum_matches_eq_1_by_hand() {
        let mut t = small_tree();
        let p = BackupParams {
            gamma: 0.5,
            aggregator: Aggregator::Sum,
            terminal_bonus: 1.0,
            ..BackupParams::paper()
        };
        t.backup(&p);
        let q = |i| t.node(NodeId(i)).unwrap().q;
        assert!(close(q(3), -0.2 + 1.0));
        assert!(close(q(2), -0.1 + 0.5 * 0.8));
        assert!(close(q(4), -0.3 + 1.0));
        // Q(1) = r + γ (Q(2) + Q(4)) = -0.4 + 0.5 (0.3 + 0.7) = 0.1
        assert!(close(q(1), 0.1));
        assert!(close(q(5), 0.5));
        assert!(close(q(0), 0.5 * (0.1 + 0.5)));
        assert!(t.node(NodeId(3)).unwrap().terminal && !t.node(NodeId(2)).unwrap().terminal);
        assert_eq!(t.select(), vec![NodeId(5)]);
    }

    #[test]
    fn backup_max_takes_the_best_child() {
        let mut t = small_tree();
        let p = BackupParams {
            gamma: 0.5,
            aggregator: Aggregator::Max,
            terminal_bonus: 1.0,
            ..BackupParams::paper()
        };
        t.backup(&p);
        let q = |i| t.node(NodeId(i)).unwrap().q;
        // Q(1) = -0.4 + 0.5 max(0.3, 0.7) = -0.05
        assert!(close(q(1), -0.05));
        assert!(close(q(0), 0.5 * 0.5));
        assert_eq!(t.select(), vec![NodeId(5)]);
        // with a large bonus the longer branch's sum wins under Sum, not under Max
        let big = BackupParams {
            gamma: 0.9,
            aggregator: Aggregator::Sum,
            terminal_bonus: 2.0,
            ..BackupParams::paper()
        };
        t.backup(&big);
        assert_eq!(t.select(), vec![NodeId(1), NodeId(4)]);
        t.backup(&BackupParams {
            aggregator: Aggregator::Max,
            ..big
        });
        assert_eq!(t.select(), vec![NodeId(5)]);
    }

    /// The finding of a capable model in the loop: rated mostly positive, eq. (1) makes a 7-node branch
    /// beat a 3-node one; the default backup does not, whatever the ratings' sign.
    #[test]
    fn the_default_backup_does_not_reward_length() {
        let long: Vec<Primitive> = (0..6)
            .map(|i| Primitive::WalkTo {
                target: Target::Point {
                    x: f64::from(i),
                    y: 1.0,
                },
            })
            .chain([climb("platform")])
            .collect();
        let short = [walk("red_box"), climb("red_box"), climb("platform")];
        for r in [0.3, 0.0, -0.2] {
            let mut t = PrimitiveTree::new("platform".into());
            t.merge_plan(PrimitiveTree::ROOT, &long).unwrap();
            t.merge_plan(PrimitiveTree::ROOT, &short).unwrap();
            let ids: Vec<NodeId> = t
                .nodes()
                .map(|n| n.id)
                .filter(|id| *id != PrimitiveTree::ROOT)
                .collect();
            for id in ids {
                t.set_evaluation(id, r, true).unwrap();
            }
            t.backup(&BackupParams::paper());
            let paper = t.select().len();
            t.backup(&BackupParams::default());
            assert_eq!(
                t.select().len(),
                3,
                "r = {r}: the default backup picks the 3-node plan"
            );
            if r > 0.0 {
                assert_eq!(paper, 7, "r = {r}: eq. (1) picks the 7-node plan");
            }
        }
    }

    #[test]
    fn terminal_bonus_only_for_goal_leaves() {
        let mut t = PrimitiveTree::new("platform".into());
        t.merge_plan(PrimitiveTree::ROOT, &[walk("red_box"), climb("red_box")])
            .unwrap();
        t.backup(&BackupParams::paper());
        assert!(!t.node(NodeId(2)).unwrap().terminal);
        assert!(close(t.node(NodeId(2)).unwrap().q, 0.0));
        t.merge_plan(NodeId(2), &[climb("platform")]).unwrap();
        t.backup(&BackupParams::paper());
        assert!(t.node(NodeId(3)).unwrap().terminal);
        assert!(close(t.node(NodeId(1)).unwrap().q, 0.81));
    }

    #[test]
    fn pruning_removes_descendants_and_is_never_selected() {
        let mut t = small_tree();
        let p = BackupParams {
            gamma: 0.5,
            aggregator: Aggregator::Sum,
            terminal_bonus: 1.0,
            ..BackupParams::paper()
        };
        t.set_evaluation(NodeId(5), -0.5, false).unwrap();
        assert_eq!(t.node(NodeId(5)).unwrap().status, NodeStatus::Pruned);
        t.backup(&p);
        assert_eq!(t.select(), vec![NodeId(1), NodeId(4)]);
        assert_eq!(t.prune(NodeId(1)).unwrap(), 4);
        for i in 1..=5 {
            assert_eq!(t.node(NodeId(i)).unwrap().status, NodeStatus::Pruned);
        }
        t.backup(&p);
        assert!(t.select().is_empty());
        assert!(close(t.node(PrimitiveTree::ROOT).unwrap().q, 0.0));
        assert!(matches!(
            t.prune(PrimitiveTree::ROOT),
            Err(PlannerError::NotPrunable(_))
        ));
        assert!(matches!(
            t.prune(NodeId(99)),
            Err(PlannerError::UnknownNode(_))
        ));
    }

    #[test]
    fn execution_moves_current_and_failure_cuts_merges() {
        let mut t = small_tree();
        let p = BackupParams::default();
        t.backup(&p);
        t.mark_executed(NodeId(1)).unwrap();
        assert_eq!(t.current(), NodeId(1));
        assert!(matches!(
            t.mark_executed(NodeId(3)),
            Err(PlannerError::NotBelowCurrent(_))
        ));
        t.mark_failed(NodeId(2)).unwrap();
        assert_eq!(t.node(NodeId(3)).unwrap().status, NodeStatus::Pruned);
        t.backup(&p);
        assert_eq!(t.select(), vec![NodeId(4)]);
        let r = t
            .merge_plan(NodeId(1), &[walk("red_box"), climb("platform")])
            .unwrap();
        assert!(r.created.is_empty() && r.cut.is_some());
        assert_eq!(
            t.path_from_current(NodeId(4)).unwrap(),
            vec![&climb("platform")]
        );
        assert!(
            !t.is_editable(NodeId(5)),
            "node 5 is not below the current node"
        );
        assert!(t.is_editable(NodeId(4)));
    }

    #[test]
    fn snapshot_serializes() {
        let mut t = small_tree();
        t.backup(&BackupParams::default());
        let s = t.snapshot("evaluated");
        assert_eq!(s.nodes.len(), 6);
        assert_eq!(s.selected, t.select());
        let json = serde_json::to_string(&s).unwrap();
        let back: TreeSnapshot = serde_json::from_str(&json).unwrap();
        assert_eq!(back, s);
    }
}
