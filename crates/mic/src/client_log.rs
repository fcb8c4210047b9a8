//! The robot client's timing log (port 9092): lines `d#key:value` (dialogue) and `v#key:value`
//! (vision), a record ended by `d#********************`. Kept as JSON Lines, one object per
//! record (`{"channel":"d","timestamp":"2024-06-09 11:20:34","first_request_response_time":0.8,
//! ...,"complete":true}`), and summarised as timing figures (mean, median, p90 per key).
//!
//! [`LogAssembler`] and [`Summary`] are pure; [`read_dir`] reads the kept files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

/// The longest line kept (longer ones are logged and skipped up to their newline).
pub const MAX_LINE_BYTES: usize = 4096;
/// The most fields one record holds; a longer one is closed as incomplete.
pub const MAX_FIELDS: usize = 64;
/// The longest key.
pub const MAX_KEY_CHARS: usize = 64;
/// File extension of the kept logs: JSON Lines, named so that `cair analyze` on a data
/// directory does not take them for session logs (`.jsonl`).
pub const EXTENSION: &str = "ndjson";

/// What the assembler made of some bytes.
#[derive(Debug, Clone, PartialEq)]
pub enum LogEvent {
    /// A finished record (a JSON object).
    Record(Value),
    /// A line that was not `c#key:value`, with why.
    BadLine(String),
}

/// Turns the client's byte stream into records; lines may be split across reads.
#[derive(Debug, Default)]
pub struct LogAssembler {
    partial: Vec<u8>,
    /// Dropping bytes up to the next newline (the line was too long).
    skipping: bool,
    open: BTreeMap<char, Map<String, Value>>,
}

impl LogAssembler {
    /// An empty assembler.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes the next bytes read from the socket.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<LogEvent> {
        let mut events = Vec::new();
        for &b in bytes {
            if b == b'\n' {
                if self.skipping {
                    self.skipping = false;
                } else {
                    let line = std::mem::take(&mut self.partial);
                    self.line(&line, &mut events);
                }
                self.partial.clear();
            } else if !self.skipping {
                self.partial.push(b);
                if self.partial.len() > MAX_LINE_BYTES {
                    events.push(LogEvent::BadLine(format!(
                        "line longer than {MAX_LINE_BYTES} bytes, skipped"
                    )));
                    self.partial.clear();
                    self.skipping = true;
                }
            }
        }
        events
    }

    /// The connection ended: a last line without newline is taken, open records are closed as
    /// incomplete.
    pub fn finish(mut self) -> Vec<LogEvent> {
        let mut events = Vec::new();
        if !self.partial.is_empty() && !self.skipping {
            let line = std::mem::take(&mut self.partial);
            self.line(&line, &mut events);
        }
        for (channel, fields) in std::mem::take(&mut self.open) {
            events.push(LogEvent::Record(record(channel, fields, false)));
        }
        events
    }

    fn line(&mut self, raw: &[u8], events: &mut Vec<LogEvent>) {
        let Ok(text) = std::str::from_utf8(raw) else {
            events.push(LogEvent::BadLine("not UTF-8".into()));
            return;
        };
        let text = text.trim_end_matches('\r').trim();
        if text.is_empty() {
            return;
        }
        let Some((channel, rest)) = text.split_once('#') else {
            events.push(LogEvent::BadLine(format!("no `#`: {}", preview(text))));
            return;
        };
        let channel = match channel {
            "d" => 'd',
            "v" => 'v',
            other => {
                events.push(LogEvent::BadLine(format!(
                    "unknown channel {:?} (d or v)",
                    preview(other)
                )));
                return;
            }
        };
        if rest.len() >= 3 && rest.chars().all(|c| c == '*') {
            let fields = self.open.remove(&channel).unwrap_or_default();
            if !fields.is_empty() {
                events.push(LogEvent::Record(record(channel, fields, true)));
            }
            return;
        }
        let Some((key, value)) = rest.split_once(':') else {
            events.push(LogEvent::BadLine(format!("no `:`: {}", preview(text))));
            return;
        };
        let key = key.trim();
        if key.is_empty()
            || key.chars().count() > MAX_KEY_CHARS
            || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            || key == "channel"
            || key == "complete"
        {
            events.push(LogEvent::BadLine(format!("bad key: {}", preview(text))));
            return;
        }
        let fields = self.open.entry(channel).or_default();
        // A record the client never ended (it was stopped mid-turn): a new timestamp, or the
        // same key again, starts the next one.
        if !fields.is_empty()
            && (key == "timestamp" || fields.contains_key(key) || fields.len() >= MAX_FIELDS)
        {
            let done = std::mem::take(fields);
            events.push(LogEvent::Record(record(channel, done, false)));
        }
        fields.insert(key.to_owned(), value_of(value.trim()));
    }
}

fn preview(text: &str) -> String {
    text.chars().take(60).collect()
}

fn value_of(text: &str) -> Value {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() => serde_json::Number::from_f64(x)
            .map_or_else(|| Value::String(text.to_owned()), Value::Number),
        _ => Value::String(text.to_owned()),
    }
}

fn record(channel: char, fields: Map<String, Value>, complete: bool) -> Value {
    let mut out = Map::new();
    out.insert("channel".into(), Value::String(channel.to_string()));
    out.extend(fields);
    out.insert("complete".into(), Value::Bool(complete));
    Value::Object(out)
}

/// The figures of one key.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyFigures {
    /// `d` or `v`.
    pub channel: String,
    /// The key (`first_request_response_time`, ...).
    pub key: String,
    /// How many values.
    pub count: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Median (linear interpolation, as numpy's default).
    pub median: f64,
    /// 90th percentile (linear interpolation).
    pub p90: f64,
}

/// Numeric values per (channel, key) of many records.
#[derive(Debug, Default)]
pub struct Summary {
    values: BTreeMap<(String, String), Vec<f64>>,
    /// Records read.
    pub records: usize,
    /// Files read.
    pub files: usize,
    /// Lines that could not be read, as `file:line: reason`.
    pub bad_lines: Vec<String>,
}

/// `q`-quantile of sorted values, linear interpolation between closest ranks.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

impl Summary {
    /// Adds one record (its numeric fields; `timestamp` and text are not timings).
    pub fn add(&mut self, record: &Value) {
        let Some(object) = record.as_object() else {
            return;
        };
        let channel = object
            .get("channel")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_owned();
        self.records += 1;
        for (key, value) in object {
            if let Some(x) = value.as_f64().filter(|x| x.is_finite())
                && !matches!(value, Value::Bool(_))
            {
                self.values
                    .entry((channel.clone(), key.clone()))
                    .or_default()
                    .push(x);
            }
        }
    }

    /// The figures of every key, by channel then key.
    pub fn figures(&self) -> Vec<KeyFigures> {
        self.values
            .iter()
            .map(|((channel, key), values)| {
                let mut sorted = values.clone();
                sorted.sort_by(f64::total_cmp);
                KeyFigures {
                    channel: channel.clone(),
                    key: key.clone(),
                    count: sorted.len(),
                    mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
                    median: quantile(&sorted, 0.5),
                    p90: quantile(&sorted, 0.9),
                }
            })
            .collect()
    }

    /// A Markdown table of [`Summary::figures`].
    pub fn table_markdown(&self) -> String {
        let mut out = format!(
            "Robot client timings: {} records from {} files\n\n| channel | key | n | mean | median | p90 |\n|---|---|---:|---:|---:|---:|\n",
            self.records, self.files
        );
        for f in self.figures() {
            out.push_str(&format!(
                "| {} | {} | {} | {:.3} | {:.3} | {:.3} |\n",
                f.channel, f.key, f.count, f.mean, f.median, f.p90
            ));
        }
        if !self.bad_lines.is_empty() {
            out.push_str(&format!(
                "\n{} unreadable lines skipped\n",
                self.bad_lines.len()
            ));
        }
        out
    }
}

/// The kept logs of a directory (`.ndjson`, and `.jsonl` written by other tools), in name order.
pub fn log_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .is_some_and(|x| x == EXTENSION || x == "jsonl")
        })
        .collect();
    files.sort();
    Ok(files)
}

/// Reads every kept log of `dir` into a [`Summary`]; unreadable lines are listed, not fatal.
pub fn read_dir(dir: &Path) -> std::io::Result<Summary> {
    let mut summary = Summary::default();
    for file in log_files(dir)? {
        let text = match std::fs::read(&file) {
            Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
            Err(e) => {
                summary.bad_lines.push(format!("{}: {e}", file.display()));
                continue;
            }
        };
        summary.files += 1;
        for (n, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            match serde_json::from_str::<Value>(line) {
                Ok(v) if v.is_object() => summary.add(&v),
                Ok(_) => summary.bad_lines.push(format!(
                    "{}:{}: not a JSON object",
                    file.display(),
                    n + 1
                )),
                Err(e) => summary
                    .bad_lines
                    .push(format!("{}:{}: {e}", file.display(), n + 1)),
            }
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn records(events: &[LogEvent]) -> Vec<Value> {
        events
            .iter()
            .filter_map(|e| match e {
                LogEvent::Record(v) => Some(v.clone()),
                LogEvent::BadLine(_) => None,
            })
            .collect()
    }

    #[test]
    fn records_from_lines_split_across_reads() {
        let text = "d#timestamp:2024-06-09 11:20:34\nd#ack_sentence_speaking_time:1.2\nd#first_request_response_time:0.8\nd#second_request_response_time:0.9\nd#********************\n";
        let mut a = LogAssembler::new();
        let mut events = Vec::new();
        for piece in text.as_bytes().chunks(7) {
            events.extend(a.feed(piece));
        }
        events.extend(a.finish());
        assert_eq!(
            records(&events),
            vec![json!({"channel": "d", "timestamp": "2024-06-09 11:20:34",
                "ack_sentence_speaking_time": 1.2, "first_request_response_time": 0.8,
                "second_request_response_time": 0.9, "complete": true})]
        );
    }

    #[test]
    fn bad_lines_are_reported_and_skipped() {
        let mut a = LogAssembler::new();
        let mut events = a.feed(b"garbage\nx#k:1\nd#no colon\n\xff\xfe\n");
        events.extend(a.feed(&vec![b'a'; MAX_LINE_BYTES + 10]));
        events.extend(a.feed(b"still the long line\nd#timestamp:t\nv#image_capture_time:0.4\nv#********************\n"));
        events.extend(a.finish());
        let bad = events
            .iter()
            .filter(|e| matches!(e, LogEvent::BadLine(_)))
            .count();
        assert_eq!(bad, 5, "{events:?}");
        let r = records(&events);
        assert_eq!(r.len(), 2, "{r:?}");
        assert_eq!(
            r[0],
            json!({"channel": "v", "image_capture_time": 0.4, "complete": true})
        );
        assert_eq!(
            r[1],
            json!({"channel": "d", "timestamp": "t", "complete": false})
        );
    }

    #[test]
    fn an_unended_record_is_closed_by_the_next_timestamp() {
        let mut a = LogAssembler::new();
        let events = a.feed(b"d#timestamp:a\nd#ack_sentence_speaking_time:2.5\nd#timestamp:b\nd#ack_sentence_speaking_time:3\nd#********************\n");
        let r = records(&events);
        assert_eq!(r.len(), 2);
        assert_eq!(r[0]["complete"], false);
        assert_eq!(r[1]["timestamp"], "b");
        assert_eq!(r[1]["complete"], true);
    }

    #[test]
    fn summary_figures() {
        let mut s = Summary::default();
        for x in [1.0, 2.0, 3.0, 4.0, 10.0] {
            s.add(&json!({"channel": "d", "first_request_response_time": x, "timestamp": "t", "complete": true}));
        }
        let f = s.figures();
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].count, 5);
        assert!((f[0].mean - 4.0).abs() < 1e-12);
        assert!((f[0].median - 3.0).abs() < 1e-12);
        // numpy.percentile([1,2,3,4,10], 90) = 7.6
        assert!((f[0].p90 - 7.6).abs() < 1e-12);
        assert!(
            s.table_markdown()
                .contains("| d | first_request_response_time | 5 | 4.000 | 3.000 | 7.600 |")
        );
    }
}
