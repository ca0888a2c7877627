//! The fitted model carried forward: forecasts and one-step residuals at a delay and
//! constants.

use super::*;

impl Problem {
    /// The forecast `steps` steps past the record with the delay `delay` and the
    /// constants at `values`, kept ([`crate::studies::predictive::forecast`]: refused
    /// above the memory limit).
    pub fn forecast(
        &self,
        delay: f64,
        values: &[f64],
        steps: usize,
    ) -> Result<crate::studies::predictive::Forecast> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::forecast(&self.on_record(&ext), steps)
    }

    /// The same forecast streamed to `each`, prediction by prediction, in flat memory
    /// ([`crate::studies::predictive::forecast_each`]); the names of the state's
    /// components are [`Problem::state_names`].
    pub fn forecast_each(
        &self,
        delay: f64,
        values: &[f64],
        steps: usize,
        each: impl FnMut(&crate::studies::predictive::Prediction) -> Result<()>,
    ) -> Result<()> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::forecast_each(&self.on_record(&ext), steps, each)
    }

    /// The normalised innovations of the record and their checks with the delay `delay`
    /// and the constants at `values` ([`crate::studies::predictive::residuals`]).
    #[cfg(feature = "optimise")]
    pub fn residuals(
        &self,
        delay: f64,
        values: &[f64],
        lags: Option<usize>,
    ) -> Result<crate::studies::predictive::Residuals> {
        let ext = self.extended(delay, values)?;
        crate::studies::predictive::residuals(&self.on_record(&ext), lags)
    }

    /// `ext` (this problem's model at a delay and constants) on the
    /// record with this problem's prior, estimator and cancel flag.
    pub fn on_record<'a>(
        &'a self,
        ext: &'a ExtendedModel,
    ) -> crate::studies::predictive::OnRecord<'a> {
        crate::studies::predictive::OnRecord {
            model: ext,
            prior: &self.online_prior,
            spec: self.spec,
            record: &self.record,
            cancel: self.cancel.as_deref(),
        }
    }
}
