//! The epoch a training loop keeps: the best on validation, or the last without validation.
//! Shared by QANet's and the depth network's trainers, so both choose the same way.

/// Whether a larger or a smaller validation figure is better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goal {
    /// Larger is better (AUC).
    Maximize,
    /// Smaller is better (WHDR, loss).
    Minimize,
}

/// The best model so far and its validation figure.
#[derive(Debug, Clone)]
pub struct BestEpoch<T> {
    goal: Goal,
    best: Option<(usize, Option<f64>, T)>,
}

impl<T> BestEpoch<T> {
    /// Nothing kept yet.
    pub fn new(goal: Goal) -> Self {
        Self { goal, best: None }
    }

    /// Offers epoch `epoch` with its validation figure (`None`: no validation) and keeps the
    /// model (made by `model` only when kept) if it is better than the one kept. Without
    /// validation the latest epoch is kept; with it, the best, the earlier on a tie; a NaN
    /// figure is never better.
    pub fn offer(&mut self, epoch: usize, figure: Option<f64>, model: impl FnOnce() -> T) {
        let better = match (&self.best, figure) {
            (None, _) => true,
            (Some(_), None) => true,
            (Some((_, None, _)), Some(_)) => true,
            (Some((_, Some(kept), _)), Some(f)) => match self.goal {
                Goal::Maximize => f > *kept,
                Goal::Minimize => f < *kept,
            },
        };
        if better {
            self.best = Some((epoch, figure, model()));
        }
    }

    /// The kept epoch and its figure.
    pub fn epoch(&self) -> Option<(usize, Option<f64>)> {
        self.best.as_ref().map(|(e, f, _)| (*e, *f))
    }

    /// The kept model, or `fallback` when no epoch was offered.
    pub fn into_model_or(self, fallback: T) -> T {
        self.best.map_or(fallback, |(_, _, m)| m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_best_the_earlier_on_ties_and_the_last_without_validation() {
        let mut auc = BestEpoch::new(Goal::Maximize);
        for (e, f) in [(0, 0.6), (1, 0.8), (2, 0.8), (3, f64::NAN), (4, 0.7)] {
            auc.offer(e, Some(f), || e);
        }
        assert_eq!(auc.epoch(), Some((1, Some(0.8))));
        let mut whdr = BestEpoch::new(Goal::Minimize);
        for (e, f) in [(0, 30.0), (1, 20.0), (2, 25.0)] {
            whdr.offer(e, Some(f), || e);
        }
        assert_eq!(whdr.into_model_or(99), 1);
        let mut none = BestEpoch::new(Goal::Minimize);
        for e in 0..3 {
            none.offer(e, None, || e);
        }
        assert_eq!(none.into_model_or(99), 2);
        assert_eq!(BestEpoch::<usize>::new(Goal::Maximize).into_model_or(7), 7);
    }
}
