//! The monitor points' head drop (the study's Fig. 13 reading): per point, the maximum head so far and the first
//! exchange after it where the head is below a fraction of it.

use serde::{Deserialize, Serialize};

/// The monitor-head drop, tracked exchange by exchange: the maximum so far and the first exchange after it where
/// the head is below `fraction` × that maximum (a new maximum clears an earlier drop).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DropTracker {
    pub max_head: Option<f64>,
    pub max_cycle: Option<u64>,
    pub drop_cycle: Option<u64>,
}

impl DropTracker {
    pub fn push(&mut self, cycle: u64, head: f64, fraction: f64) {
        match self.max_head {
            Some(m) if head <= m => {
                if self.drop_cycle.is_none() && m > 0.0 && head < fraction * m {
                    self.drop_cycle = Some(cycle);
                }
            }
            _ => {
                self.max_head = Some(head);
                self.max_cycle = Some(cycle);
                self.drop_cycle = None;
            }
        }
    }
}

/// The head-drop cycle of a whole series of (cycle, head): the first sample after the (first) global maximum
/// whose head is below `fraction` × the maximum; None if the maximum is not positive or the head never drops so
/// far. Equal to what `DropTracker` reports at the end of the series.
pub fn head_drop_cycle(series: &[(u64, f64)], fraction: f64) -> Option<u64> {
    let mut t = DropTracker::default();
    for &(c, h) in series {
        t.push(c, h, fraction);
    }
    t.drop_cycle
}
