//! The kinds of column of every table the library writes (a run's, a forecast's, the
//! diagnostics', a fit's profile): one name table at the bottom of the layers, so that the
//! model checks a parameter's name against it and the run and the studies write their
//! layouts from it.

/// A kind of column of the tables the library writes: a run's (`run::TableLayout`), a
/// forecast's ([`crate::studies::predictive::Forecast::columns`]), the diagnostics of
/// `simulate --diagnostics`, the delays of a fit (the first column of its profile, the
/// names of its estimates). The layouts are written in these columns and nothing else,
/// so [`Column::clash`] — what a parameter's name may not be — is derived from them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Column {
    /// `t`, the grid time.
    Time,
    /// `x1..xn`, the true state.
    State,
    /// `y1..yM`, the samples.
    Sample,
    /// `u1..uL`, the known input (model.md §12).
    Input,
    /// `m_<name>`, an estimate's mean (a forecast's `m_y1..` too).
    Mean,
    /// `var_<name>`, its variance.
    Variance,
    /// `loglik`, the cumulative log-likelihood (model.md §9).
    Loglik,
    /// `ptd_bound_ratio`, a diagnostic of `simulate --diagnostics`.
    PtdBoundRatio,
    /// `min_eig_p`, a diagnostic of `simulate --diagnostics`.
    MinEigP,
    /// `delay`, the state delay a fit profiles.
    Delay,
    /// `input_delay`, the dead time a fit profiles (model.md §12).
    InputDelay,
    /// `delay2, delay3, ..`, a further state delay a fit profiles (model.md §3, "Several
    /// delays"): `delay{i}` is `h_i`.
    FurtherDelay,
}

/// How a [`Column`]'s names are formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pattern {
    /// The one name.
    Fixed(&'static str),
    /// The prefix and a number `1, 2, ..`.
    Numbered(&'static str),
    /// The prefix and another column's name.
    Prefixed(&'static str),
}

impl Column {
    /// Every kind of column.
    pub const ALL: &'static [Column] = &[
        Column::Time,
        Column::State,
        Column::Sample,
        Column::Input,
        Column::Mean,
        Column::Variance,
        Column::Loglik,
        Column::PtdBoundRatio,
        Column::MinEigP,
        Column::Delay,
        Column::InputDelay,
        Column::FurtherDelay,
    ];

    /// The diagnostics columns of `simulate --diagnostics`, in order.
    pub const DIAGNOSTICS: [Column; 2] = [Column::PtdBoundRatio, Column::MinEigP];

    const fn pattern(self) -> Pattern {
        match self {
            Column::Time => Pattern::Fixed("t"),
            Column::State => Pattern::Numbered("x"),
            Column::Sample => Pattern::Numbered("y"),
            Column::Input => Pattern::Numbered("u"),
            Column::Mean => Pattern::Prefixed("m_"),
            Column::Variance => Pattern::Prefixed("var_"),
            Column::Loglik => Pattern::Fixed("loglik"),
            Column::PtdBoundRatio => Pattern::Fixed("ptd_bound_ratio"),
            Column::MinEigP => Pattern::Fixed("min_eig_p"),
            Column::Delay => Pattern::Fixed("delay"),
            Column::InputDelay => Pattern::Fixed("input_delay"),
            Column::FurtherDelay => Pattern::Numbered("delay"),
        }
    }

    /// The column's name (`t`, `loglik`, …), or its prefix (`x`, `m_`, …).
    pub const fn name(self) -> &'static str {
        match self.pattern() {
            Pattern::Fixed(s) | Pattern::Numbered(s) | Pattern::Prefixed(s) => s,
        }
    }

    /// The `i`-th of a numbered column, 1-based: `x3`, `y1`, `u2`.
    pub fn numbered(self, i: usize) -> String {
        format!("{}{i}", self.name())
    }

    /// A prefixed column of `name`: `m_theta`, `var_x1`.
    pub fn of(self, name: &str) -> String {
        format!("{}{name}", self.name())
    }

    /// What the column holds, for a message.
    pub const fn help(self) -> &'static str {
        match self {
            Column::Time => "the grid time",
            Column::State => "the true state of a simulated run",
            Column::Sample => "the samples, and a forecast's m_y1.., var_y1..",
            Column::Input => "the known input of a record or a simulated run, model.md §12",
            Column::Mean => "the estimates' means",
            Column::Variance => "the estimates' variances",
            Column::Loglik => "the cumulative log-likelihood",
            Column::PtdBoundRatio | Column::MinEigP => {
                "a covariance diagnostic of simulate --diagnostics"
            }
            Column::Delay => "the state delay fit profiles, its profile's first column",
            Column::InputDelay => "the dead time fit profiles, model.md §12",
            Column::FurtherDelay => "a further state delay fit profiles, model.md §3",
        }
    }

    /// The columns of this kind for a message: `loglik`, `u1, u2, ..`, `m_<name>`.
    pub fn family(self) -> String {
        match self.pattern() {
            Pattern::Fixed(s) => s.to_owned(),
            Pattern::Numbered(p) => format!("{p}1, {p}2, .."),
            Pattern::Prefixed(p) => format!("{p}<name>"),
        }
    }

    /// Whether `name` is a column of this kind.
    pub fn matches(self, name: &str) -> bool {
        match self.pattern() {
            Pattern::Fixed(s) => name == s,
            Pattern::Numbered(p) => name
                .strip_prefix(p)
                .is_some_and(|rest| !rest.is_empty() && rest.chars().all(|c| c.is_ascii_digit())),
            Pattern::Prefixed(p) => name.starts_with(p),
        }
    }

    /// The column a parameter named `name` would collide with, if any. A parameter's
    /// columns are `name` (a simulated run's truth), `m_name` and `var_name`; none of
    /// them meets another table column exactly when `name` is of none of the kinds of
    /// [`Column::ALL`] (no fixed name begins with a prefix).
    ///
    /// ```
    /// use tdfilter::run::Column;
    /// assert_eq!(Column::clash("u1"), Some(Column::Input));
    /// assert_eq!(Column::clash("m_theta"), Some(Column::Mean));
    /// assert_eq!(Column::clash("theta"), None);
    /// ```
    pub fn clash(name: &str) -> Option<Column> {
        Column::ALL.iter().copied().find(|c| c.matches(name))
    }
}
