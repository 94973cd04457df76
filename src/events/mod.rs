//! Key events from the left-right foot distance (paper section 3.1, spec section 3): the
//! distance curve, its extrema, their gait labels, the complete cycles they form, and foot
//! contacts as a validation signal.

mod contacts;
mod detect;
mod json;

pub use contacts::{Contacts, contact_onsets, detect_contacts, detect_contacts_of};
pub use detect::{DistanceMode, EventAnalysis, EventOptions, FootDistance, analyse, find_extrema, foot_distance};
pub use json::{EventsDocument, EventsJsonError};

/// Which foot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// What a key event marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// A maximum of the foot distance in gait: double support, `side` is the foot touching down.
    Strike,
    /// A minimum of the foot distance in gait: `side` is the foot swinging past.
    #[serde(rename = "midswing")]
    MidSwing,
    /// An extremum of the foot distance in a motion that is not gait.
    Extremum,
}

/// One key event at a sub-frame time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyEvent {
    pub kind: EventKind,
    pub side: Option<Side>,
    pub t_secs: f64,
    /// True for a maximum of the foot distance, false for a minimum.
    pub is_max: bool,
}

/// A complete cycle: from `start` to `end` with its half-cycle split at `mid`
/// (KET1, KET3, KET5 for gait).
///
/// # Invariants
/// `start_secs < mid_secs < end_secs`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cycle {
    pub start_secs: f64,
    pub mid_secs: f64,
    pub end_secs: f64,
}

impl Cycle {
    pub fn duration_secs(&self) -> f64 {
        self.end_secs - self.start_secs
    }
}

/// The complete cycles that a sorted event list contains. Gait: every run of five events
/// strike, mid-swing, strike (other foot), mid-swing, strike (first foot again). Other motion:
/// every minimum, maximum, minimum triple (for a kick, the split is the largest foot distance).
pub fn cycles_from_events(events: &[KeyEvent]) -> Vec<Cycle> {
    let mut out = Vec::new();
    for i in 0..events.len() {
        let e = &events[i];
        if e.kind == EventKind::Strike && i + 4 < events.len() {
            let w = &events[i..i + 5];
            let kinds_ok = w[1].kind == EventKind::MidSwing
                && w[2].kind == EventKind::Strike
                && w[3].kind == EventKind::MidSwing
                && w[4].kind == EventKind::Strike;
            let sides_ok = w[0].side.is_some() && w[2].side == w[0].side.map(Side::other) && w[4].side == w[0].side;
            if kinds_ok && sides_ok {
                out.push(Cycle { start_secs: w[0].t_secs, mid_secs: w[2].t_secs, end_secs: w[4].t_secs });
            }
        }
        if e.kind == EventKind::Extremum && !e.is_max && i + 2 < events.len() {
            let w = &events[i..i + 3];
            if w[1].kind == EventKind::Extremum && w[1].is_max && w[2].kind == EventKind::Extremum && !w[2].is_max {
                out.push(Cycle { start_secs: w[0].t_secs, mid_secs: w[1].t_secs, end_secs: w[2].t_secs });
            }
        }
    }
    out.retain(|c| c.start_secs < c.mid_secs && c.mid_secs < c.end_secs);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(kind: EventKind, side: Option<Side>, t: f64, is_max: bool) -> KeyEvent {
        KeyEvent { kind, side, t_secs: t, is_max }
    }

    #[test]
    fn gait_cycles_need_alternating_feet() {
        use EventKind::*;
        use Side::*;
        let events = vec![
            ev(Strike, Some(Left), 0.0, true),
            ev(MidSwing, Some(Right), 0.25, false),
            ev(Strike, Some(Right), 0.5, true),
            ev(MidSwing, Some(Left), 0.75, false),
            ev(Strike, Some(Left), 1.0, true),
            ev(MidSwing, Some(Right), 1.25, false),
            ev(Strike, Some(Left), 1.5, true),
        ];
        let cycles = cycles_from_events(&events);
        assert_eq!(cycles, vec![Cycle { start_secs: 0.0, mid_secs: 0.5, end_secs: 1.0 }]);
    }

    #[test]
    fn other_motion_cycles_are_min_max_min() {
        use EventKind::*;
        let events =
            vec![ev(Extremum, None, 0.1, false), ev(Extremum, None, 0.4, true), ev(Extremum, None, 0.9, false)];
        assert_eq!(cycles_from_events(&events), vec![Cycle { start_secs: 0.1, mid_secs: 0.4, end_secs: 0.9 }]);
    }
}
