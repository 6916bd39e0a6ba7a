//! The episode loop: observe, propose, evaluate, select, execute, advise, edit or replan, until the goal or
//! the budget; and how an executed primitive changes what the planner knows.

use super::*;

impl Episode<'_, '_> {
    pub(super) fn cfg(&self) -> &PlannerConfig {
        &self.planner.config
    }

    pub(super) fn spent(&self) -> crate::Spent {
        crate::Spent {
            cost_usd: self.cost_usd,
            roles: self.roles.clone(),
        }
    }

    pub(super) fn emit(&mut self, event: EpisodeEvent) {
        self.sink.on_event(&TimedEvent {
            time_s: self.time_s,
            event,
        });
    }

    pub(super) fn log(&mut self, level: LogLevel, message: String) {
        self.emit(EpisodeEvent::Log { level, message });
    }

    pub(super) fn snapshot(&mut self, reason: &str) {
        let s = self.tree.snapshot(reason);
        self.emit(EpisodeEvent::Tree(s));
    }

    fn observe<E: Environment + ?Sized>(&mut self, env: &mut E) {
        let obs = env.observe();
        if obs.time_s.is_finite() {
            self.time_s = obs.time_s;
        }
        // What the robot saw on its way counts as seen, as much as what it sees where it stopped.
        self.poses.extend(
            obs.seen_on_the_way
                .iter()
                .map(|v| (v.position_m, v.yaw_rad)),
        );
        self.poses.push((obs.robot.position_m, obs.robot.yaw_rad));
        self.emit(EpisodeEvent::Observed {
            observation: obs.clone(),
            world: None,
        });
        self.obs = Some(obs);
    }

    pub(super) fn scene(&self, role: LlmRole) -> SceneFacts {
        let empty;
        let obs = match &self.obs {
            Some(obs) => obs,
            None => {
                empty = empty_observation();
                &empty
            }
        };
        match self.cfg().prompts {
            PromptVersion::V1 => SceneFacts::new(&self.task, obs, &self.learned),
            PromptVersion::V2 => SceneFacts::new_v2(&self.task, obs, &self.learned),
            // The looks go to the roles that write plans.
            PromptVersion::V4 if matches!(role, LlmRole::Proposer | LlmRole::Arborist) => {
                SceneFacts::new_v4(&self.task, obs, &self.learned, &self.poses)
            }
            PromptVersion::V3 | PromptVersion::V4 => {
                SceneFacts::new_v3(&self.task, obs, &self.learned, &self.poses)
            }
            // One unseen_m for every role; the looks again only for the roles that write plans.
            PromptVersion::V5 => SceneFacts::new_v5(
                &self.task,
                obs,
                &self.learned,
                &self.poses,
                matches!(role, LlmRole::Proposer | LlmRole::Arborist),
            ),
        }
    }

    /// Prompts v2 or later.
    pub(super) fn v2(&self) -> bool {
        self.cfg().prompts >= PromptVersion::V2
    }

    /// The role's system message in the configured prompts.
    pub(super) fn system(&self, role: LlmRole) -> &'static str {
        crate::system_prompt(role, self.cfg().prompts, self.cfg().backup.rates_costs())
    }

    /// The role's answer schema in the configured prompts.
    pub(super) fn schema(&self, role: LlmRole) -> Value {
        let options = SchemaOptions {
            reasoning: self.cfg().reasoning,
            costs: self.v2() && self.cfg().backup.rates_costs(),
        };
        answer_schema_with(role, &self.cfg().skills, self.steps_left(), options)
    }

    pub(super) fn steps_left(&self) -> u32 {
        self.task.max_primitives.saturating_sub(self.executed)
    }

    pub(super) fn failed_facts(&self) -> Vec<FailedFact> {
        let current = self.tree.current();
        self.failed
            .iter()
            .map(|(at, p, why)| FailedFact {
                primitive: p.clone(),
                why: *why,
                here: *at == current,
            })
            .collect()
    }

    /// The whole loop; returns why the episode ended.
    pub(super) async fn run<E: Environment + ?Sized>(
        &mut self,
        env: &mut E,
    ) -> Result<EndReason, PlannerError> {
        let method = self.cfg().method;
        self.observe(env);
        if let Some(fault) = env.fault() {
            return Ok(environment_failed(&fault));
        }
        let k = if method == Method::Tree {
            self.cfg().k
        } else {
            1
        };
        // Proposals in a row that left no executable plan; a proposal that gave one (an exploring plan
        // that ran to its end included) starts the count again.
        let mut stalls = 0;
        if let Replan::Empty = self.grow(k, None).await? {
            stalls += 1;
        }
        loop {
            // Once the model is unavailable no call can help: end now rather than after the episode's
            // remaining calls have failed too (each one a full round of the client's retries).
            if self.model_failure.is_some() {
                return Ok(EndReason::ModelUnavailable);
            }
            if env.goal_reached() {
                return Ok(EndReason::GoalReached);
            }
            if self.executed >= self.task.max_primitives {
                return Ok(EndReason::BudgetExhausted);
            }
            let skeleton = self.tree.select();
            let Some(&next) = skeleton.first() else {
                if method == Method::WithoutReplan {
                    return Ok(EndReason::NoPlanLeft);
                }
                if stalls >= self.cfg().max_stalls {
                    return Ok(EndReason::GaveUp { proposals: stalls });
                }
                self.replanned("no executable plan left");
                match self.grow(k, None).await? {
                    Replan::Empty => stalls += 1,
                    Replan::Done => stalls = 0,
                }
                continue;
            };
            let outcome = self.execute(env, next)?;
            if let Some(fault) = env.fault() {
                return Ok(environment_failed(&fault));
            }
            if env.goal_reached() {
                return Ok(EndReason::GoalReached);
            }
            if self.executed >= self.task.max_primitives {
                return Ok(EndReason::BudgetExhausted);
            }
            self.observe(env);
            if let Some(fault) = env.fault() {
                return Ok(environment_failed(&fault));
            }
            let replanned = match method {
                Method::WithoutReplan => false,
                Method::StepBased => {
                    self.replanned("step-based: new plan after every step");
                    self.single_replan(None).await?;
                    true
                }
                Method::FailureBased => {
                    if !outcome.is_success() {
                        self.replanned("failure-based: the step failed");
                        self.single_replan(None).await?;
                    }
                    !outcome.is_success()
                }
                Method::CognitionBased => {
                    let advice = self.advise(&outcome).await;
                    if advice.replan {
                        self.replanned(&format!("advisor: {}", advice.suggestion));
                        self.single_replan(Some(advice.suggestion)).await?;
                    }
                    advice.replan
                }
                Method::Tree => {
                    let advice = self.advise(&outcome).await;
                    if advice.replan {
                        self.replanned(&format!("advisor: {}", advice.suggestion));
                        self.arborist(&advice.suggestion).await?;
                    }
                    advice.replan
                }
            };
            if replanned && !self.tree.select().is_empty() {
                stalls = 0;
            }
        }
    }

    fn replanned(&mut self, reason: &str) {
        self.replans += 1;
        let step = self.executed;
        self.emit(EpisodeEvent::Replanned {
            step,
            reason: reason.to_owned(),
        });
    }

    /// Executes the pending node `id` (a child of the current node).
    fn execute<E: Environment + ?Sized>(
        &mut self,
        env: &mut E,
        id: NodeId,
    ) -> Result<SkillOutcome, PlannerError> {
        let primitive = self
            .tree
            .node(id)
            .and_then(|n| n.primitive.clone())
            .ok_or(PlannerError::UnknownNode(id))?;
        let from = self.tree.current();
        let outcome = env.execute(&primitive);
        self.executed += 1;
        if outcome.duration_s.is_finite() && outcome.duration_s > 0.0 {
            self.time_s += outcome.duration_s;
        }
        if let Primitive::PushTo { object, .. } = &primitive {
            match outcome.failure {
                None => {
                    self.learned.insert(object.clone(), Movability::Movable);
                }
                // A box that has moved is movable: a later push that does not move it was held by
                // something (a jam), which does not make the box immovable.
                Some(FailureReason::Immovable)
                    if self.learned.get(object) != Some(&Movability::Movable) =>
                {
                    self.learned.insert(object.clone(), Movability::Immovable);
                }
                Some(_) => {}
            }
        }
        match outcome.failure {
            None => self.tree.mark_executed(id)?,
            Some(why) => {
                self.tree.mark_failed(id)?;
                self.failed.push((from, primitive.clone(), why));
            }
        }
        self.tree.backup(&self.planner.config.backup);
        let step = self.executed;
        self.last = Some(LastStep {
            primitive: primitive.clone(),
            failed: outcome.failure,
            detail: outcome.detail.clone(),
        });
        self.emit(EpisodeEvent::Executed {
            step,
            node: Some(id),
            primitive,
            outcome: outcome.clone(),
            world: None,
        });
        let reason = format!("executed {id}");
        self.snapshot(&reason);
        Ok(outcome)
    }
}

fn empty_observation() -> Observation {
    Observation {
        step: 0,
        time_s: 0.0,
        robot: arbornav_core::RobotState {
            position_m: arbornav_core::Vec3::default(),
            yaw_rad: 0.0,
            standing_on: None,
        },
        objects: Vec::new(),
        new_objects: Vec::new(),
        revised_objects: Vec::new(),
        seen_on_the_way: Vec::new(),
    }
}
