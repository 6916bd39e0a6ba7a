//! The language-model calls of the four roles: the request, the answer's validation with one repair
//! turn, the accounting, and how each role's answer changes the tree.

use super::*;

/// A parsed answer with the raw text it came from.
struct Answer {
    json: Value,
    raw: String,
}

/// What a role's check made of an answer.
struct Checked<T> {
    value: T,
    rejected: Vec<String>,
    /// Whether the answer is good enough that a repair turn would not help.
    complete: bool,
}

impl Episode<'_, '_> {
    fn request(&mut self, role: LlmRole, messages: Vec<Message>, schema: Value) -> ChatRequest {
        let seed = request_seed(self.cfg().seed, self.requests);
        self.requests += 1;
        let mut request = ChatRequest::new(messages)
            .with_schema(role.as_str(), schema)
            .with_temperature(self.cfg().temperature)
            .with_seed(seed)
            .with_label(role.as_str())
            .with_prompt_version(self.cfg().prompts.as_str());
        if let Some(n) = self.cfg().max_tokens.get(role.as_str()) {
            request = request.with_max_tokens(*n);
        }
        request
    }

    /// Accounts for one finished call and emits its record; returns the answer's JSON.
    fn record(
        &mut self,
        role: LlmRole,
        request: ChatRequest,
        result: Result<ChatResponse, LlmError>,
    ) -> Result<Answer, String> {
        let name = role.as_str();
        match result {
            Ok(response) => {
                self.model_failures_in_a_row = 0;
                let cost_usd = match self.planner.ledger.record(
                    name,
                    &response,
                    &self.planner.config.pricing_model,
                ) {
                    Ok(c) => c,
                    Err(e) => {
                        self.log(LogLevel::Warning, format!("{name} call not priced: {e}"));
                        0.0
                    }
                };
                self.cost_usd += cost_usd;
                let stats = self.roles.entry(name.to_owned()).or_default();
                stats.calls += 1;
                stats.prompt_tokens += u64::from(response.usage.prompt_tokens);
                stats.completion_tokens += u64::from(response.usage.completion_tokens);
                stats.cost_usd += cost_usd;
                let json = response
                    .json
                    .clone()
                    .or_else(|| arbornav_llm::extract_json(&response.text));
                if json.is_none() {
                    stats.invalid_answers += 1;
                }
                let raw = response.text.clone();
                self.emit(EpisodeEvent::LlmCall(LlmCallRecord {
                    role,
                    request,
                    response: Some(response),
                    error: None,
                    cost_usd,
                }));
                json.map(|json| Answer { json, raw })
                    .ok_or_else(|| "the answer contains no JSON".to_owned())
            }
            Err(e) => {
                // A call can fail after the server billed it (a rejected answer): it is paid for,
                // and the episode's cost (which the cost cap reads) includes it.
                let cost_usd = match self.planner.ledger.record_failed(
                    name,
                    &e,
                    &self.planner.config.pricing_model,
                ) {
                    Ok(c) => c,
                    Err(pe) => {
                        self.log(LogLevel::Warning, format!("{name} call not priced: {pe}"));
                        0.0
                    }
                };
                self.cost_usd += cost_usd;
                let stats = self.roles.entry(name.to_owned()).or_default();
                stats.calls += 1;
                if let Some(usage) = e.billed_usage() {
                    stats.prompt_tokens += u64::from(usage.prompt_tokens);
                    stats.completion_tokens += u64::from(usage.completion_tokens);
                }
                stats.cost_usd += cost_usd;
                let error = e.to_string();
                if e.is_invalid_answer() {
                    stats.invalid_answers += 1;
                } else {
                    self.model_failures_in_a_row += 1;
                    self.last_model_failure = Some((name.to_owned(), error.clone()));
                    if self.model_failures_in_a_row >= MODEL_FAILURES_TO_GIVE_UP
                        && self.model_failure.is_none()
                    {
                        self.model_failure = self.last_model_failure.clone();
                    }
                }
                self.emit(EpisodeEvent::LlmCall(LlmCallRecord {
                    role,
                    request,
                    response: None,
                    error: Some(error.clone()),
                    cost_usd,
                }));
                Err(error)
            }
        }
    }

    /// Asks `role`, checks the answer, and runs up to `max_repairs` repair turns that send the rejected
    /// reasons back. Returns the last usable value (`None` if no answer was usable) and every reason
    /// rejected along the way, prefixed by its attempt.
    async fn ask_checked<T>(
        &mut self,
        role: LlmRole,
        facts: String,
        schema: Value,
        check: impl Fn(&Self, &Value) -> Checked<T>,
    ) -> (Option<T>, Vec<String>) {
        let mut messages = vec![Message::system(self.system(role)), Message::user(facts)];
        let mut best = None;
        let mut all_rejected = Vec::new();
        for attempt in 0..=self.cfg().max_repairs {
            if self.model_failure.is_some() {
                break;
            }
            let request = self.request(role, messages.clone(), schema.clone());
            let planner = self.planner;
            let result = planner.model.complete(&request).await;
            let answer = match self.record(role, request, result) {
                Ok(a) => a,
                Err(e) => {
                    self.log(
                        LogLevel::Warning,
                        format!("{role} call {attempt} failed: {e}"),
                    );
                    if e.contains("contains no JSON") {
                        // Whatever came back is not usable; say so once and ask again.
                        messages.push(Message::user(
                            "Your answer was not JSON. Answer with the JSON object only.",
                        ));
                    }
                    continue;
                }
            };
            let checked = check(self, &answer.json);
            if !checked.rejected.is_empty() {
                if let Some(stats) = self.roles.get_mut(role.as_str()) {
                    stats.invalid_answers += 1;
                }
                self.log(
                    LogLevel::Warning,
                    format!(
                        "{role} answer partly rejected: {}",
                        checked.rejected.join("; ")
                    ),
                );
            }
            let complete = checked.complete;
            // An incomplete answer always says why, so that the repair turn carries a reason.
            let rejected = if checked.rejected.is_empty() {
                "the answer gave nothing usable".to_owned()
            } else {
                checked.rejected.join("; ")
            };
            all_rejected.extend(
                checked
                    .rejected
                    .iter()
                    .map(|r| format!("attempt {}: {r}", attempt + 1)),
            );
            best = Some(checked.value);
            if complete {
                break;
            }
            messages.push(Message::assistant(answer.raw));
            messages.push(Message::user(format!(
                "Rejected: {rejected}. Answer again with the whole JSON object, fixing only these points."
            )));
        }
        (best, all_rejected)
    }

    /// The pending plans below the current node other than the selected one, best first (at most 4):
    /// what the advisor of prompts v2 sees besides the plan being executed.
    fn alternatives(&self) -> Vec<Vec<Primitive>> {
        let skeleton = self.tree.select();
        let pending = self.tree.pending();
        let mut leaves: Vec<&crate::tree::TreeNode> = pending
            .iter()
            .copied()
            .filter(|n| !pending.iter().any(|c| c.parent == Some(n.id)))
            .filter(|n| skeleton.last() != Some(&n.id))
            .collect();
        leaves.sort_by(|a, b| b.q.total_cmp(&a.q).then(a.id.cmp(&b.id)));
        leaves
            .into_iter()
            .take(4)
            .filter_map(|n| self.tree.path_from_current(n.id).ok())
            .map(|path| path.into_iter().cloned().collect())
            .collect()
    }

    fn node_fact(&self, id: NodeId) -> Option<NodeFact> {
        let n = self.tree.node(id)?;
        Some(NodeFact {
            id,
            parent: n.parent?,
            primitive: n.primitive.clone()?,
        })
    }

    fn checker<'a>(&'a self, scene: &'a SceneFacts) -> AnswerChecker<'a> {
        AnswerChecker {
            scene,
            skills: &self.planner.config.skills,
            max_steps: self.steps_left() as usize,
        }
    }

    /// Proposes `k` plans from the current node, merges them, evaluates (tree method) and backs up.
    pub(super) async fn grow(
        &mut self,
        k: u32,
        suggestion: Option<String>,
    ) -> Result<Replan, PlannerError> {
        let plans = self.propose(k, suggestion).await;
        let current = self.tree.current();
        for plan in &plans {
            let report = self.tree.merge_plan(current, plan)?;
            if let Some(cut) = report.cut {
                self.log(LogLevel::Info, format!("proposed plan cut short: {cut}"));
            }
        }
        self.snapshot("proposed");
        let new = self.tree.unevaluated();
        if self.cfg().method == Method::Tree {
            self.evaluate(new).await?;
        } else {
            // The single-plan methods execute a plan as proposed: no evaluator.
            for id in new {
                self.tree.set_evaluation(id, 0.0, true)?;
            }
        }
        self.tree.backup(&self.planner.config.backup);
        self.snapshot("evaluated");
        Ok(if self.tree.select().is_empty() {
            Replan::Empty
        } else {
            Replan::Done
        })
    }

    /// The single-plan methods' replan: forget the rest of the plan, ask for a new one.
    pub(super) async fn single_replan(
        &mut self,
        suggestion: Option<String>,
    ) -> Result<Replan, PlannerError> {
        self.tree.prune_pending();
        self.grow(1, suggestion).await
    }

    async fn propose(&mut self, k: u32, suggestion: Option<String>) -> Vec<Vec<Primitive>> {
        let scene = self.scene(LlmRole::Proposer);
        let max_steps = self.steps_left();
        let schema = self.schema(LlmRole::Proposer);
        let rejected = if self.v2() {
            std::mem::take(&mut self.proposal_rejected)
        } else {
            Vec::new()
        };
        let facts = |k: u32| ProposerFacts {
            instruction: self.task.instruction.clone(),
            k,
            max_steps,
            skills: skill_library(&self.task.robot, &self.cfg().skills, self.cfg().prompts),
            scene: scene.clone(),
            failed: self.failed_facts(),
            suggestion: suggestion.clone(),
            rejected: rejected.clone(),
        };
        let check = |ep: &Self, v: &Value, k: u32| {
            let p = check_proposals(v, &ep.checker(&scene), k as usize);
            let complete = !p.plans.is_empty() || p.declined;
            Checked {
                value: p.plans,
                rejected: p.rejected,
                complete,
            }
        };
        if self.model_failure.is_some() {
            return Vec::new();
        }
        if self.cfg().proposal_mode == ProposalMode::Parallel && k > 1 {
            let text = to_json(&facts(1));
            let requests: Vec<ChatRequest> = (0..k)
                .map(|_| {
                    let messages = vec![
                        Message::system(self.system(LlmRole::Proposer)),
                        Message::user(text.clone()),
                    ];
                    self.request(LlmRole::Proposer, messages, schema.clone())
                })
                .collect();
            let planner = self.planner;
            let results =
                futures::future::join_all(requests.iter().map(|r| planner.model.complete(r))).await;
            let mut plans = Vec::new();
            for (request, result) in requests.into_iter().zip(results) {
                match self.record(LlmRole::Proposer, request, result) {
                    Ok(answer) => {
                        let checked = check(self, &answer.json, 1);
                        if !checked.rejected.is_empty() {
                            if let Some(stats) = self.roles.get_mut("proposer") {
                                stats.invalid_answers += 1;
                            }
                            self.remember_rejections(&checked.rejected);
                            let why = checked.rejected.join("; ");
                            self.log(
                                LogLevel::Warning,
                                format!("proposer answer rejected: {why}"),
                            );
                        }
                        plans.extend(checked.value);
                    }
                    Err(e) => self.log(LogLevel::Warning, format!("proposer call failed: {e}")),
                }
            }
            return plans;
        }
        let text = to_json(&facts(k));
        let (plans, rejected) = self
            .ask_checked(LlmRole::Proposer, text, schema, |ep, v| check(ep, v, k))
            .await;
        self.remember_rejections(&rejected);
        plans.unwrap_or_default()
    }

    /// Keeps the latest proposal rejections (at most 6, without repeats) for the next proposal's facts.
    fn remember_rejections(&mut self, rejected: &[String]) {
        for r in rejected {
            // "attempt 2: plan 0: ..." → "plan 0: ...": the attempt number means nothing to a new request.
            let r = r
                .split_once(": ")
                .filter(|(a, _)| a.starts_with("attempt "))
                .map_or(r.as_str(), |(_, r)| r);
            let r: String = r.chars().take(300).collect();
            if !self.proposal_rejected.contains(&r) {
                self.proposal_rejected.push(r);
            }
        }
        let n = self.proposal_rejected.len();
        if n > 6 {
            self.proposal_rejected.drain(..n - 6);
        }
    }

    /// Rates `ids` in one request and prunes the non-executable ones.
    async fn evaluate(&mut self, ids: Vec<NodeId>) -> Result<(), PlannerError> {
        if ids.is_empty() {
            return Ok(());
        }
        let current = self.tree.current();
        let mut shown = BTreeSet::new();
        for &id in &ids {
            let mut at = id;
            while at != current && shown.insert(at) {
                match self.tree.node(at).and_then(|n| n.parent) {
                    Some(p) => at = p,
                    None => break,
                }
            }
        }
        let nodes: Vec<NodeFact> = shown.iter().filter_map(|id| self.node_fact(*id)).collect();
        let scene = self.scene(LlmRole::Evaluator);
        let schema = self.schema(LlmRole::Evaluator);
        let text = to_json(&EvaluatorFacts {
            scene,
            current,
            nodes,
            rate: ids.clone(),
            steps_left: self.v2().then(|| self.steps_left()),
        });
        let asked = ids.clone();
        let ratings = self
            .ask_checked(LlmRole::Evaluator, text, schema, |_, v| {
                let r = check_ratings(v, &asked);
                let mut rejected = r.rejected;
                if !r.missing.is_empty() {
                    let missing: Vec<String> =
                        r.missing.iter().map(|id| id.0.to_string()).collect();
                    rejected.push(format!("nodes {} not rated", missing.join(", ")));
                }
                Checked {
                    complete: r.missing.is_empty(),
                    value: r.ratings,
                    rejected,
                }
            })
            .await
            .0
            .unwrap_or_default();
        let mut defaulted = Vec::new();
        for id in ids {
            let (r, executable) = match ratings.get(&id) {
                Some(&rating) => rating,
                None => {
                    defaulted.push(id.to_string());
                    (
                        self.tree
                            .node(id)
                            .and_then(|n| n.primitive.as_ref())
                            .map_or(0.0, prior_reward),
                        true,
                    )
                }
            };
            self.tree.set_evaluation(id, r, executable)?;
        }
        if !defaulted.is_empty() {
            let list = defaulted.join(", ");
            self.log(
                LogLevel::Warning,
                format!("evaluator gave no rating for {list}: prior reward, assumed executable"),
            );
        }
        Ok(())
    }

    /// The advisor's decision after a step (or the obvious one without a call when nothing happened).
    pub(super) async fn advise(&mut self, outcome: &SkillOutcome) -> AdvisorDecision {
        let step = self.executed;
        let (new_objects, revised) = self
            .obs
            .as_ref()
            .map(|o| (o.new_objects.clone(), o.revised_objects.clone()))
            .unwrap_or_default();
        let decision = if outcome.is_success()
            && new_objects.is_empty()
            && revised.is_empty()
            && !self.cfg().advise_every_step
        {
            AdvisorDecision {
                step,
                cognition: Cognition::None,
                replan: false,
                suggestion: "not asked: the step succeeded and nothing new was observed".into(),
            }
        } else {
            let Some(last) = self.last.clone() else {
                return AdvisorDecision {
                    step,
                    cognition: Cognition::None,
                    replan: false,
                    suggestion: String::new(),
                };
            };
            let plan: Vec<Primitive> = self
                .tree
                .select()
                .iter()
                .filter_map(|id| self.tree.node(*id)?.primitive.clone())
                .collect();
            let scene = self.scene(LlmRole::Advisor);
            let schema = self.schema(LlmRole::Advisor);
            let alternatives = if self.v2() {
                self.alternatives()
            } else {
                Vec::new()
            };
            let facts = AdvisorFacts {
                scene,
                last,
                new_objects: new_objects.clone(),
                revised: revised.clone(),
                plan,
                steps_left: self.steps_left(),
                alternatives,
            };
            let text = to_json(&facts);
            let advice = self
                .ask_checked(LlmRole::Advisor, text, schema, |_, v| {
                    match check_advice(v) {
                        Ok(a) => Checked {
                            value: Some(a),
                            rejected: Vec::new(),
                            complete: true,
                        },
                        Err(e) => Checked {
                            value: None,
                            rejected: vec![e],
                            complete: false,
                        },
                    }
                })
                .await
                .0
                .flatten();
            match advice {
                Some(a) => AdvisorDecision {
                    step,
                    cognition: a.cognition,
                    replan: a.replan,
                    suggestion: a.suggestion,
                },
                None => {
                    // Fallback: the cognition the facts show, and replan on anything but "none".
                    let cognition = if !outcome.is_success() {
                        Cognition::Failure
                    } else if !new_objects.is_empty() {
                        Cognition::NewObject
                    } else if !revised.is_empty() {
                        Cognition::Revaluation
                    } else {
                        Cognition::None
                    };
                    self.log(
                        LogLevel::Warning,
                        "advisor gave no usable answer: decided by rule".into(),
                    );
                    AdvisorDecision {
                        step,
                        cognition,
                        replan: cognition != Cognition::None,
                        suggestion: "fallback rule: replan on any new cognition".into(),
                    }
                }
            }
        };
        self.emit(EpisodeEvent::Advice(decision.clone()));
        decision
    }

    /// The arborist's edit from the advisor's suggestion, then evaluation of what it added, and backup.
    pub(super) async fn arborist(&mut self, suggestion: &str) -> Result<(), PlannerError> {
        let Some(last) = self.last.clone() else {
            return Ok(());
        };
        let scene = self.scene(LlmRole::Arborist);
        let current = self.tree.current();
        let nodes: Vec<NodeFact> = self
            .tree
            .pending()
            .iter()
            .filter_map(|n| self.node_fact(n.id))
            .collect();
        let k = self.cfg().k;
        let schema = self.schema(LlmRole::Arborist);
        let facts = ArboristFacts {
            scene: scene.clone(),
            last,
            suggestion: suggestion.to_owned(),
            current,
            nodes,
            skeleton: self.tree.select(),
            k,
            max_steps: self.steps_left(),
            failed: self.failed_facts(),
        };
        let text = to_json(&facts);
        let (edit, rejected) = self
            .ask_checked(LlmRole::Arborist, text, schema, |ep, v| {
                let edit = check_edit(v, &ep.tree, &ep.checker(&scene), k as usize);
                let complete =
                    edit.rejected.is_empty() || !(edit.prune.is_empty() && edit.add.is_empty());
                let rejected = edit.rejected.clone();
                Checked {
                    value: edit,
                    rejected,
                    complete,
                }
            })
            .await;
        let Some(mut edit) = edit else {
            self.log(
                LogLevel::Warning,
                "arborist gave no usable answer: tree left as it was".into(),
            );
            self.emit(EpisodeEvent::Arborist(ArboristEdit {
                prune: Vec::new(),
                add: Vec::new(),
                rejected,
            }));
            return Ok(());
        };
        // Report what every attempt had rejected, not only the last one.
        edit.rejected = rejected;
        for id in edit.prune.clone() {
            if let Err(e) = self.tree.prune(id) {
                edit.rejected.push(format!("prune {id}: {e}"));
            }
        }
        for branch in &edit.add {
            match self.tree.merge_plan(branch.parent, &branch.primitives) {
                Ok(report) => {
                    if let Some(cut) = report.cut {
                        edit.rejected
                            .push(format!("branch under {}: cut short: {cut}", branch.parent));
                    }
                }
                Err(e) => edit
                    .rejected
                    .push(format!("branch under {}: {e}", branch.parent)),
            }
        }
        self.emit(EpisodeEvent::Arborist(edit));
        let new = self.tree.unevaluated();
        self.evaluate(new).await?;
        self.tree.backup(&self.planner.config.backup);
        self.snapshot("arborist");
        Ok(())
    }
}

/// Compact JSON of a facts block. Serializing these plain structs cannot fail; an empty object stands in
/// if it ever did, and the model's answer is then rejected by validation like any other bad answer.
fn to_json<T: Serialize>(facts: &T) -> String {
    serde_json::to_string(facts).unwrap_or_else(|_| "{}".to_owned())
}
