//! The fit problem: a system with constants to fit, a prior, a record and an estimator, and
//! the model at a delay and constants.

use super::*;

impl Problem {
    /// The likelihood of `record` under `system` (the user's linear delay system, model.md
    /// §3) with the filter's `prior` over the extended state `z = [x, θ]`, run by `spec`'s
    /// estimator on the record's grid, as a function of the delay and of `constants`:
    /// every constant must name something in the system (an unknown parameter, a noise
    /// scale), the prior must be over the extended state and the samples of the length
    /// the observation gives.
    pub fn new(
        system: LinearDelaySystem,
        prior: Prior<Dyn>,
        record: Record,
        spec: EstimatorSpec,
        constants: Vec<FittedConstant>,
    ) -> Result<Self> {
        let ext = extend(&system)?;
        // a model without delayed feedback carries the delay extend resolved: the one the
        // profile and the report start from
        let mut system = system;
        system.state.delay.get_or_insert(ext.delays.state);
        prior.check_dim(ext.dim())?;
        if record.obs_dim() != ext.obs_dim() {
            return Err(Error::Length {
                what: "record (its samples against observation.a's rows)".into(),
                expected: ext.obs_dim(),
                found: record.obs_dim(),
            });
        }
        let parameters = ext.parameters.clone();
        for (i, c) in constants.iter().enumerate() {
            if constants[..i].contains(c) {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!("`{c}` is named twice"),
                });
            }
            let names = system.names();
            let unknown = |message: String| Error::Invalid {
                what: "fit".into(),
                message: format!(
                    "`{c}`: {message} (what can be fitted: {})",
                    fittable_list(&system)
                ),
            };
            match c {
                FittedConstant::Parameter(name) if !names.iter().any(|(n, _)| n == name) => {
                    return Err(unknown(format!("the scenario has no name `{name}`")));
                }
                FittedConstant::Intensity(name) if !parameters.contains(name) => {
                    return Err(unknown(format!(
                        "`{name}` is not a parameter of the extended state, so it has no intensity"
                    )));
                }
                FittedConstant::ModelNoise
                    if system
                        .state
                        .b
                        .iter()
                        .flatten()
                        .any(|e| matches!(e, Entry::Unknown(_))) =>
                {
                    return Err(unknown(
                        "model.b has names: fit them, not a common scale".into(),
                    ));
                }
                FittedConstant::ObservationNoise
                    if system
                        .observation
                        .b
                        .iter()
                        .flatten()
                        .chain(&system.observation.noise_std)
                        .any(|e| matches!(e, Entry::Unknown(_))) =>
                {
                    return Err(unknown(
                        "the observation noise has names: fit them, not a common scale".into(),
                    ));
                }
                _ => {}
            }
            if let FittedConstant::Intensity(name) = c
                && constants.contains(&FittedConstant::Parameter(name.clone()))
            {
                return Err(Error::Invalid {
                    what: "fit".into(),
                    message: format!(
                        "`{c}`: {name} is fitted as a constant, so it has no intensity"
                    ),
                });
            }
        }
        let n = ext.n;
        let fitted: Vec<usize> = constants
            .iter()
            .filter_map(|c| match c {
                FittedConstant::Parameter(name) => {
                    parameters.iter().position(|p| p == name).map(|j| n + j)
                }
                _ => None,
            })
            .collect();
        let keep: Vec<usize> = (0..ext.dim()).filter(|i| !fitted.contains(i)).collect();
        let online_prior = prior.marginal(&keep);
        let roles = system.names();
        let positive = constants
            .iter()
            .map(|c| match c {
                FittedConstant::Parameter(name) => roles
                    .iter()
                    .any(|(n, r)| n == name && *r == NameRole::NoiseFactor),
                _ => true,
            })
            .collect();
        Ok(Self {
            system,
            prior,
            online_prior,
            record,
            spec,
            constants,
            positive,
            parameters,
            n,
            counters: std::sync::Arc::default(),
            no_signal_memo: std::sync::Arc::default(),
            cancel: None,
            profiled: DelayKind::State,
        })
    }

    /// [`Problem::new`] for a validated case's system and prior; the record must lie on
    /// the case's grid spacing.
    pub fn from_case(
        v: &Validated,
        record: Record,
        spec: EstimatorSpec,
        constants: Vec<FittedConstant>,
    ) -> Result<Self> {
        if ((record.dt() - v.run.dt) / v.run.dt).abs() > 1e-9 {
            return Err(Error::Invalid {
                what: "record".into(),
                message: format!(
                    "its dt = {} is not the scenario's run.dt = {}",
                    record.dt(),
                    v.run.dt
                ),
            });
        }
        Self::new(v.system.clone(), v.prior.clone(), record, spec, constants)
    }

    /// Stop (with [`Error::Cancelled`]) soon after `flag` is set, e.g. by an interrupt.
    pub fn cancel_on(mut self, flag: std::sync::Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// [`Error::Cancelled`] once the cancel flag is set.
    pub(super) fn check_cancel(&self) -> Result<()> {
        crate::run::Cancellable::new(self.cancel.as_deref()).check()
    }

    /// The fitted constants.
    pub fn constants(&self) -> &[FittedConstant] {
        &self.constants
    }

    /// The likelihood evaluations so far (each one run of the estimator over the record).
    pub fn evaluations(&self) -> usize {
        self.counters.evaluations.load(Ordering::Relaxed)
    }

    /// The candidates (delays, pairs of a joint profile) whose maximum is done so far: the
    /// progress of [`Problem::profile`] and [`Problem::joint_profile`].
    pub fn candidates_done(&self) -> usize {
        self.counters.candidates.load(Ordering::Relaxed)
    }

    /// The same problem profiling the delay `kind` — the known input's dead time `τ`
    /// (model.md §12), a further state delay (model.md §3, "Several delays") — instead of
    /// the state delay `h`: every "delay" of [`Problem::profile`], [`Problem::loglik`] and
    /// the report is then that one. An error unless the model has it.
    pub fn profiling(mut self, kind: DelayKind) -> Result<Self> {
        check_has_delay(&self.system, kind)?;
        self.profiled = kind;
        Ok(self)
    }

    /// Which delay is profiled.
    pub fn profiled(&self) -> DelayKind {
        self.profiled
    }

    /// Whether the record's input is the same at every row (then it excites nothing and
    /// its dead time is not identified).
    pub(super) fn constant_input(&self) -> bool {
        let r = &self.record;
        r.inputs() > 0 && (1..r.steps()).all(|k| r.input(k) == r.input(0))
    }

    /// The system's value of the profiled delay ([`Problem::profiled`]).
    pub fn delay(&self) -> f64 {
        delay_of(&self.system, self.profiled)
    }

    /// Where the optimiser starts: a parameter at its prior mean, a scale at 1, an intensity
    /// at the system's value (1 unless given).
    pub fn start(&self) -> Vec<f64> {
        self.constants
            .iter()
            .map(|c| match c {
                FittedConstant::Parameter(name) => match self.system.values.get(name) {
                    Some(&v) => v,
                    None => self.prior.m0()[self.n + self.index(name)],
                },
                FittedConstant::ModelNoise | FittedConstant::ObservationNoise => 1.0,
                FittedConstant::Intensity(name) => {
                    self.system.intensities.get(name).copied().unwrap_or(1.0)
                }
            })
            .collect()
    }

    pub(super) fn index(&self, name: &str) -> usize {
        self.parameters.iter().position(|p| p == name).unwrap_or(0)
    }

    /// The system with `delay` and the constants at `values`: a parameter fitted as a
    /// constant is a known entry (and leaves the extended state), a noise scale multiplies
    /// its factor, an intensity replaces the parameter's.
    pub fn system_with(&self, delay: f64, values: &[f64]) -> LinearDelaySystem {
        let mut s = self.system.clone();
        set_delay(&mut s, self.profiled, delay);
        let scale = |entries: &mut dyn Iterator<Item = &mut Entry>, v: f64| {
            for e in entries {
                if let Entry::Known(b) = e {
                    *b *= v;
                }
            }
        };
        for (c, &v) in self.constants.iter().zip(values) {
            match c {
                FittedConstant::Parameter(name) => s = s.with_constant(name, v),
                FittedConstant::ModelNoise => scale(&mut s.state.b.iter_mut().flatten(), v),
                FittedConstant::ObservationNoise => {
                    let obs = &mut s.observation;
                    scale(&mut obs.b.iter_mut().flatten().chain(&mut obs.noise_std), v)
                }
                FittedConstant::Intensity(name) => {
                    s.intensities.insert(name.clone(), v);
                }
            }
        }
        s
    }

    /// The same problem for the model without the delayed term of the state delay `term`
    /// (its `a_delay = 0`, model.md §9 "Model choice"; [`DelayKind::State`] the first,
    /// [`DelayKind::Further`] a `[[model.delayed]]` one): the names that stood only there
    /// leave the fitted constants and the extended state (the prior's marginal over what
    /// stays). Its maximum against this one's is the likelihood-ratio test of the term.
    pub fn without_delayed_term(&self, term: DelayKind) -> Result<Self> {
        let mut system = self.system.clone();
        let matrix = match term {
            DelayKind::State => &mut system.state.a_delay,
            DelayKind::Further(i) if i < system.state.delayed.len() => {
                &mut system.state.delayed[i].a_delay
            }
            _ => {
                return Err(Error::Invalid {
                    what: "--without-delay".into(),
                    message: format!("the model has no delayed term of {}", term.noun()),
                });
            }
        };
        for e in matrix.iter_mut().flatten() {
            *e = Entry::Known(0.0);
        }
        let names: Vec<String> = system.names().into_iter().map(|(n, _)| n).collect();
        system.values.retain(|n, _| names.contains(n));
        system.intensities.retain(|n, _| names.contains(n));
        let remaining = extend(&system)?.parameters;
        let keep: Vec<usize> = (0..self.n)
            .chain(
                self.parameters
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| remaining.contains(p))
                    .map(|(j, _)| self.n + j),
            )
            .collect();
        let constants = self
            .constants
            .iter()
            .filter(|c| match c {
                FittedConstant::Parameter(n) => names.contains(n),
                FittedConstant::Intensity(n) => remaining.contains(n),
                _ => true,
            })
            .cloned()
            .collect();
        let mut problem = Self::new(
            system,
            self.prior.marginal(&keep),
            self.record.clone(),
            self.spec,
            constants,
        )?;
        problem.cancel = self.cancel.clone();
        problem.counters = self.counters.clone();
        problem.no_signal_memo = self.no_signal_memo.clone();
        // the null model profiles the same delay (not identified there when it is the term's)
        problem.profiled = self.profiled;
        Ok(problem)
    }

    /// The names of the extended state's components with the constants fitted (`x1 ..
    /// xn`, then the parameters left in it): a forecast's columns.
    pub fn state_names(&self) -> Result<Vec<String>> {
        let values = self.start();
        Ok(self.extended(self.delay(), &values)?.state_names())
    }

    /// The extended model (Theorem 2's construction) of [`Problem::system_with`]: what each
    /// evaluation, forecast and residual check runs on.
    pub(super) fn extended(&self, delay: f64, values: &[f64]) -> Result<ExtendedModel> {
        extend(&self.system_with(delay, values))
    }
}

/// An error unless `system` has the delay `kind`: a delayed input term for `τ`, the
/// `[[model.delayed]]` term for a further state delay.
pub(super) fn check_has_delay(system: &LinearDelaySystem, kind: DelayKind) -> Result<()> {
    let (has, what, message) = match kind {
        DelayKind::State => (true, String::new(), String::new()),
        DelayKind::Input => (
            !system.state.bu_delay.is_empty(),
            "--input-delay".to_owned(),
            "the model has no delayed input term (bu_delay, model.md §12)".to_owned(),
        ),
        DelayKind::Further(i) => (
            i < system.state.delayed.len(),
            format!("--delay {}", kind.symbol()),
            format!(
                "the model has {} state delay(s): {} would be [[model.delayed]] number {} (model.md §3, \"Several delays\")",
                system.state.delayed.len() + 1,
                kind.symbol(),
                i + 1
            ),
        ),
    };
    if has {
        Ok(())
    } else {
        Err(Error::Invalid { what, message })
    }
}

/// The value of the delay `kind` in `system` (`h` resolved by [`Problem::new`]; `τ` 0
/// without one).
pub(super) fn delay_of(system: &LinearDelaySystem, kind: DelayKind) -> f64 {
    match kind {
        DelayKind::State => system.state.delay.unwrap_or(f64::NAN),
        DelayKind::Input => system.state.input_delay.unwrap_or(0.0),
        DelayKind::Further(i) => system.state.delayed.get(i).map_or(f64::NAN, |t| t.delay),
    }
}

/// `system` with the delay `kind` set to `value` (a further delay the system does not have
/// is left alone: [`check_has_delay`] refused it before).
pub(super) fn set_delay(system: &mut LinearDelaySystem, kind: DelayKind, value: f64) {
    match kind {
        DelayKind::State => system.state.delay = Some(value),
        DelayKind::Input => system.state.input_delay = Some(value),
        DelayKind::Further(i) => {
            if let Some(t) = system.state.delayed.get_mut(i) {
                t.delay = value;
            }
        }
    }
}
