//! The key-event file format that `cyclify events --json` prints and `cyclify loop --events`
//! and the editor read back:
//! `{"events": [{"kind", "side", "t_secs", "frame"}], "cycles": [{"start_secs", "mid_secs", "end_secs"}]}`.
//! An optional `"max"` on each event says whether it is a maximum of the foot distance; when
//! absent it follows from the kind (strikes are maxima, mid-swings minima) or, for plain
//! extrema, from alternation with the neighbours.

use super::{Cycle, EventKind, KeyEvent, Side, cycles_from_events};

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EventsDocument {
    pub events: Vec<EventRecord>,
    #[serde(default)]
    pub cycles: Vec<Cycle>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EventRecord {
    pub kind: EventKind,
    pub side: Option<Side>,
    pub t_secs: f64,
    pub frame: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<bool>,
}

/// Why an events file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum EventsJsonError {
    #[error("line {line}, column {column}: {message}")]
    Syntax { line: usize, column: usize, message: String },
    #[error("event {index}: the time {t_secs} is not finite or lies outside the clip (0 to {duration_secs} s)")]
    OutOfRange { index: usize, t_secs: f64, duration_secs: f64 },
    #[error("event {index}: events must be sorted by time ({t_secs} s comes after {previous_secs} s)")]
    Unsorted { index: usize, t_secs: f64, previous_secs: f64 },
    #[error("event {index}: a {kind} needs a side (\"left\" or \"right\")")]
    MissingSide { index: usize, kind: &'static str },
}

impl EventsDocument {
    /// The document for a list of events of a clip with frame time `dt`.
    pub fn new(events: &[KeyEvent], dt: f64) -> EventsDocument {
        EventsDocument {
            events: events
                .iter()
                .map(|e| EventRecord {
                    kind: e.kind,
                    side: e.side,
                    t_secs: e.t_secs,
                    frame: e.t_secs / dt,
                    max: (e.kind == EventKind::Extremum).then_some(e.is_max),
                })
                .collect(),
            cycles: cycles_from_events(events),
        }
    }

    /// Parses the JSON text.
    pub fn parse(text: &str) -> Result<EventsDocument, EventsJsonError> {
        serde_json::from_str(text).map_err(|e| EventsJsonError::Syntax {
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The events, checked against a clip of `duration_secs`. Times rule (`frame` is
    /// informative).
    pub fn to_events(&self, duration_secs: f64) -> Result<Vec<KeyEvent>, EventsJsonError> {
        let mut out: Vec<KeyEvent> = Vec::with_capacity(self.events.len());
        for (index, r) in self.events.iter().enumerate() {
            if !r.t_secs.is_finite() || r.t_secs < 0.0 || r.t_secs > duration_secs + 1e-9 {
                return Err(EventsJsonError::OutOfRange { index, t_secs: r.t_secs, duration_secs });
            }
            if let Some(prev) = out.last()
                && r.t_secs < prev.t_secs
            {
                return Err(EventsJsonError::Unsorted { index, t_secs: r.t_secs, previous_secs: prev.t_secs });
            }
            let is_max = match (r.kind, r.max) {
                (EventKind::Strike, _) => true,
                (EventKind::MidSwing, _) => false,
                (EventKind::Extremum, Some(m)) => m,
                (EventKind::Extremum, None) => out.last().is_none_or(|p| !p.is_max),
            };
            if r.kind != EventKind::Extremum && r.side.is_none() {
                let kind = if r.kind == EventKind::Strike { "strike" } else { "midswing" };
                return Err(EventsJsonError::MissingSide { index, kind });
            }
            out.push(KeyEvent { kind: r.kind, side: r.side, t_secs: r.t_secs, is_max });
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors() {
        let events = vec![
            KeyEvent { kind: EventKind::Strike, side: Some(Side::Left), t_secs: 0.1, is_max: true },
            KeyEvent { kind: EventKind::MidSwing, side: Some(Side::Right), t_secs: 0.4, is_max: false },
        ];
        let doc = EventsDocument::new(&events, 0.1);
        let text = doc.to_json();
        assert!(text.contains("\"midswing\"") && text.contains("\"left\""));
        let back = EventsDocument::parse(&text).unwrap().to_events(1.0).unwrap();
        assert_eq!(back, events);
        assert!(matches!(doc.to_events(0.2), Err(EventsJsonError::OutOfRange { index: 1, .. })));
        assert!(matches!(EventsDocument::parse("{\"events\": [}"), Err(EventsJsonError::Syntax { line: 1, .. })));
        let unsorted = r#"{"events":[{"kind":"extremum","side":null,"t_secs":0.5,"frame":5},{"kind":"extremum","side":null,"t_secs":0.2,"frame":2}]}"#;
        assert!(matches!(
            EventsDocument::parse(unsorted).unwrap().to_events(1.0),
            Err(EventsJsonError::Unsorted { .. })
        ));
    }
}
