//! The turn XML of the recorder and the pieces it carries.
//!
//! ```xml
//! <response><profile_id value="ID">text<speaking_time>2.051</speaking_time></profile_id>...</response>
//! ```
//!
//! Decisions (the 2023 client leaves these open):
//! - **512-character limit**: a piece's text longer than [`MAX_PIECE_CHARS`] characters
//!   (Unicode scalar values) is *truncated* at a character boundary, when parsed, built with
//!   [`Piece::new`] or merged, rather than rejected: the conforming recorder never sends more,
//!   and losing a whole robot turn for an over-long transcript would be worse than losing
//!   its tail (the statistics only use the word count and the time).
//! - **Text**: the direct text of `<profile_id>` (before and after `<speaking_time>`, CDATA
//!   included) is concatenated, unescaped and trimmed of surrounding whitespace. Unknown
//!   child elements of `<profile_id>` are skipped (newer recorders may add some); unknown
//!   elements directly in `<response>` are an error.
//! - **Merged time**: the two decimal strings are added *exactly* in decimal, keeping as
//!   many decimals as the longer one (`"2.051" + "0.82"` = `"2.871"`, `"1.5" + "1.5"` =
//!   `"3.0"`), so merging never adds binary rounding noise such as `2.8710000000000004`.
//!   Times that are not plain decimals (`"1e1"`) are added as `f64` and written in Rust's
//!   shortest round-trip form.

use std::borrow::Cow;

use quick_xml::Reader;
use quick_xml::events::{BytesEnd, BytesStart, BytesText, Event};

use crate::DialogueError;

/// The most characters a piece's text may have (the client's recorder bound).
pub const MAX_PIECE_CHARS: usize = 512;

/// One piece of a turn: what one speaker said without interruption.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    pub profile_id: String,
    /// Lower-case text without punctuation, at most 512 characters.
    pub text: String,
    /// Duration in seconds, as the decimal string of the XML (kept to round-trip exactly).
    pub speaking_time: String,
}

impl Piece {
    /// A piece whose text is cut to [`MAX_PIECE_CHARS`] characters. The time is kept as
    /// given; [`Piece::seconds`] tells whether it is valid.
    pub fn new(
        profile_id: impl Into<String>,
        text: impl Into<String>,
        speaking_time: impl Into<String>,
    ) -> Self {
        let mut text = text.into();
        truncate_chars(&mut text, MAX_PIECE_CHARS);
        Self {
            profile_id: profile_id.into(),
            text,
            speaking_time: speaking_time.into(),
        }
    }

    /// A piece from a measured duration, written with millisecond precision (`"2.051"`),
    /// as the recorder measures it.
    pub fn from_seconds(
        profile_id: impl Into<String>,
        text: impl Into<String>,
        seconds: f64,
    ) -> Result<Self, DialogueError> {
        if !(seconds.is_finite() && seconds >= 0.0) {
            return Err(DialogueError::InvalidTime {
                field: "speaking_time".into(),
                value: seconds.to_string(),
            });
        }
        Ok(Self::new(profile_id, text, format!("{seconds:.3}")))
    }

    /// The count of whitespace-separated words, as the client counts `number_of_words`.
    pub fn number_of_words(&self) -> u64 {
        self.text.split_whitespace().count() as u64
    }

    /// The speaking time in seconds: finite and non-negative, else an error.
    pub fn seconds(&self) -> Result<f64, DialogueError> {
        parse_seconds(&self.speaking_time).ok_or_else(|| DialogueError::InvalidTime {
            field: "speaking_time".into(),
            value: self.speaking_time.clone(),
        })
    }
}

/// A dialogue turn: the pieces in speaking order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Turn {
    pub pieces: Vec<Piece>,
}

impl Turn {
    /// Parses the recorder's XML. Every piece has a non-empty profile id and a valid
    /// (finite, non-negative) speaking time, and there is at least one piece.
    pub fn from_xml(xml: &str) -> Result<Self, DialogueError> {
        // A byte-order mark is not text before the root, whatever wrote it.
        let xml = xml.strip_prefix('\u{feff}').unwrap_or(xml);
        let mut reader = Reader::from_str(xml);
        // Before the root: only the prolog (declaration, comments, processing
        // instructions, doctype) and whitespace.
        loop {
            match read(&mut reader)? {
                Event::Start(e) => {
                    let name = element_name(&e);
                    if name != "response" {
                        return Err(DialogueError::WrongRoot(name));
                    }
                    break;
                }
                Event::Empty(e) => {
                    let name = element_name(&e);
                    if name != "response" {
                        return Err(DialogueError::WrongRoot(name));
                    }
                    return Err(DialogueError::EmptyTurn);
                }
                Event::Text(t) if is_blank(&t) => {}
                Event::Text(_) | Event::CData(_) => {
                    return Err(DialogueError::Xml(
                        "text outside the root element (not an XML turn)".into(),
                    ));
                }
                Event::End(_) => return Err(DialogueError::Xml("unexpected end tag".into())),
                Event::Eof => return Err(DialogueError::Xml("no root element".into())),
                Event::Decl(_) | Event::Comment(_) | Event::PI(_) | Event::DocType(_) => {}
            }
        }
        let mut pieces = Vec::new();
        loop {
            match read(&mut reader)? {
                Event::Start(e) if e.name().as_ref() == b"profile_id" => {
                    let profile_id = profile_id_of(&e, pieces.len())?;
                    pieces.push(read_piece(&mut reader, profile_id, pieces.len())?);
                }
                Event::Empty(e) if e.name().as_ref() == b"profile_id" => {
                    profile_id_of(&e, pieces.len())?;
                    return Err(DialogueError::MissingSpeakingTime {
                        index: pieces.len(),
                    });
                }
                Event::Start(e) | Event::Empty(e) => {
                    return Err(DialogueError::UnexpectedElement {
                        element: element_name(&e),
                        place: "inside <response>",
                    });
                }
                Event::End(_) => break,
                Event::Text(t) if is_blank(&t) => {}
                Event::Text(_) | Event::CData(_) => {
                    return Err(DialogueError::Xml("text directly inside <response>".into()));
                }
                Event::Eof => return Err(DialogueError::Xml("<response> is not closed".into())),
                Event::Decl(_) | Event::Comment(_) | Event::PI(_) | Event::DocType(_) => {}
            }
        }
        // After the root: only comments, processing instructions and whitespace.
        loop {
            match read(&mut reader)? {
                Event::Eof => break,
                Event::Text(t) if is_blank(&t) => {}
                Event::Comment(_) | Event::PI(_) => {}
                _ => {
                    return Err(DialogueError::Xml("content after the root element".into()));
                }
            }
        }
        if pieces.is_empty() {
            return Err(DialogueError::EmptyTurn);
        }
        Ok(Self { pieces })
    }

    /// Writes the recorder's XML (no declaration, no indentation), escaping text and ids.
    pub fn to_xml(&self) -> String {
        let mut writer = quick_xml::Writer::new(Vec::with_capacity(64 + 128 * self.pieces.len()));
        // Writing into a Vec cannot fail, and every event below is balanced.
        let mut write = |event: Event<'_>| {
            writer
                .write_event(event)
                .expect("writing XML into a Vec<u8> cannot fail");
        };
        write(Event::Start(BytesStart::new("response")));
        for piece in &self.pieces {
            let mut start = BytesStart::new("profile_id");
            start.push_attribute(("value", piece.profile_id.as_str()));
            write(Event::Start(start));
            write(Event::Text(BytesText::new(&piece.text)));
            write(Event::Start(BytesStart::new("speaking_time")));
            write(Event::Text(BytesText::new(&piece.speaking_time)));
            write(Event::End(BytesEnd::new("speaking_time")));
            write(Event::End(BytesEnd::new("profile_id")));
        }
        write(Event::End(BytesEnd::new("response")));
        // Only &str went in, so the bytes are UTF-8.
        String::from_utf8(writer.into_inner()).expect("quick-xml wrote UTF-8 from &str")
    }

    /// Merges consecutive pieces of one speaker, as the recorder does before sending:
    /// texts joined with a space (empty texts add nothing), times added exactly in decimal
    /// (see the module docs), the merged text cut to [`MAX_PIECE_CHARS`]. Errors when a
    /// time to be added is not valid.
    pub fn merge_consecutive(&self) -> Result<Turn, DialogueError> {
        let mut merged: Vec<Piece> = Vec::with_capacity(self.pieces.len());
        for piece in &self.pieces {
            match merged.last_mut() {
                Some(last) if last.profile_id == piece.profile_id => {
                    last.speaking_time = add_times(&last.speaking_time, &piece.speaking_time)?;
                    if last.text.is_empty() {
                        last.text.clone_from(&piece.text);
                    } else if !piece.text.is_empty() {
                        last.text.push(' ');
                        last.text.push_str(&piece.text);
                    }
                    truncate_chars(&mut last.text, MAX_PIECE_CHARS);
                }
                _ => merged.push(piece.clone()),
            }
        }
        Ok(Turn { pieces: merged })
    }

    /// The speaker of the first piece.
    pub fn first_speaker(&self) -> Option<&str> {
        self.pieces.first().map(|p| p.profile_id.as_str())
    }

    /// The speaker of the last piece (the next request's `prev_speaker_info.id`).
    pub fn last_speaker(&self) -> Option<&str> {
        self.pieces.last().map(|p| p.profile_id.as_str())
    }

    /// Total speaking time of the turn in seconds.
    pub fn total_seconds(&self) -> Result<f64, DialogueError> {
        self.pieces.iter().map(Piece::seconds).sum()
    }
}

/// What a client sent as `client_sentence`: the multi-party clients' XML turn, or the
/// plain text of CAIR's single-user clients.
#[derive(Debug, Clone, PartialEq)]
pub enum ClientSentence {
    Turn(Turn),
    PlainText(String),
}

impl ClientSentence {
    /// Whether a `client_sentence` is meant as an XML turn: its first non-whitespace
    /// character is `<`. Plain-text sentences are speech-to-text output with punctuation
    /// stripped, so they never start with `<`.
    pub fn looks_like_xml(sentence: &str) -> bool {
        sentence
            .trim_start_matches(|c: char| c.is_whitespace() || c == '\u{feff}')
            .starts_with('<')
    }

    /// Tells the two forms apart with [`ClientSentence::looks_like_xml`]; a sentence that
    /// looks like XML but is not a valid turn is an error, not plain text.
    pub fn parse(sentence: &str) -> Result<Self, DialogueError> {
        if Self::looks_like_xml(sentence) {
            Turn::from_xml(sentence).map(Self::Turn)
        } else {
            Ok(Self::PlainText(sentence.trim().to_owned()))
        }
    }
}

/// Parses a speaking time: a decimal (surrounding whitespace allowed) that is finite and
/// non-negative.
pub(crate) fn parse_seconds(text: &str) -> Option<f64> {
    text.trim()
        .parse::<f64>()
        .ok()
        .filter(|s| s.is_finite() && *s >= 0.0)
}

/// Adds two valid speaking times, exactly when both are plain decimals.
fn add_times(a: &str, b: &str) -> Result<String, DialogueError> {
    let invalid = |value: &str| DialogueError::InvalidTime {
        field: "speaking_time".into(),
        value: value.to_owned(),
    };
    let fa = parse_seconds(a).ok_or_else(|| invalid(a))?;
    let fb = parse_seconds(b).ok_or_else(|| invalid(b))?;
    Ok(add_decimal(a.trim(), b.trim()).unwrap_or_else(|| (fa + fb).to_string()))
}

/// `digits[.digits]` split into its integer and fraction digits.
fn split_decimal(s: &str) -> Option<(&str, &str)> {
    let (int, frac) = s.split_once('.').unwrap_or((s, ""));
    let digits = |p: &str| p.bytes().all(|b| b.is_ascii_digit());
    (digits(int) && digits(frac) && !(int.is_empty() && frac.is_empty())).then_some((int, frac))
}

/// Exact decimal sum of two plain decimals, `None` when either is not one or they are too
/// long for a u128 (then the caller falls back to f64).
fn add_decimal(a: &str, b: &str) -> Option<String> {
    let (ia, fa) = split_decimal(a)?;
    let (ib, fb) = split_decimal(b)?;
    let frac_len = fa.len().max(fb.len());
    if ia.len().max(ib.len()) + frac_len > 36 {
        return None;
    }
    let scaled = |int: &str, frac: &str| -> Option<u128> {
        let mut digits = String::with_capacity(int.len() + frac_len);
        digits.push_str(int);
        digits.push_str(frac);
        digits.extend(std::iter::repeat_n('0', frac_len - frac.len()));
        if digits.is_empty() {
            return Some(0);
        }
        digits.parse().ok()
    };
    let sum = scaled(ia, fa)? + scaled(ib, fb)?;
    let unit = 10u128.pow(frac_len as u32);
    Some(if frac_len == 0 {
        sum.to_string()
    } else {
        format!("{}.{:0width$}", sum / unit, sum % unit, width = frac_len)
    })
}

/// Cuts `text` to at most `max` characters, at a character boundary.
fn truncate_chars(text: &mut String, max: usize) {
    if let Some((byte, _)) = text.char_indices().nth(max) {
        text.truncate(byte);
    }
}

fn read<'a>(reader: &mut Reader<&'a [u8]>) -> Result<Event<'a>, DialogueError> {
    reader
        .read_event()
        .map_err(|e| DialogueError::Xml(format!("at byte {}: {e}", reader.error_position())))
}

fn element_name(e: &BytesStart<'_>) -> String {
    String::from_utf8_lossy(e.name().as_ref()).into_owned()
}

fn is_blank(t: &BytesText<'_>) -> bool {
    t.iter().all(u8::is_ascii_whitespace)
}

fn unescape<'a>(t: &BytesText<'a>) -> Result<Cow<'a, str>, DialogueError> {
    t.unescape().map_err(|e| DialogueError::Xml(e.to_string()))
}

fn profile_id_of(e: &BytesStart<'_>, index: usize) -> Result<String, DialogueError> {
    // Every attribute is read, so a duplicate or malformed one is an error (it makes
    // the document not well-formed), not silently skipped.
    let mut value = None;
    for attr in e.attributes() {
        let attr = attr.map_err(|err| DialogueError::Xml(err.to_string()))?;
        if attr.key.as_ref() == b"value" {
            let text = attr
                .unescape_value()
                .map_err(|err| DialogueError::Xml(err.to_string()))?;
            value = Some(text.into_owned());
        }
    }
    match value {
        Some(v) if !v.trim().is_empty() => Ok(v),
        _ => Err(DialogueError::MissingProfileId { index }),
    }
}

/// Reads a `<profile_id>` after its start tag, up to and including its end tag.
fn read_piece(
    reader: &mut Reader<&[u8]>,
    profile_id: String,
    index: usize,
) -> Result<Piece, DialogueError> {
    let mut text = String::new();
    let mut speaking_time: Option<String> = None;
    loop {
        match read(reader)? {
            Event::Text(t) => text.push_str(&unescape(&t)?),
            Event::CData(c) => {
                text.push_str(&c.decode().map_err(|e| DialogueError::Xml(e.to_string()))?)
            }
            Event::Start(e) if e.name().as_ref() == b"speaking_time" => {
                if speaking_time.is_some() {
                    return Err(DialogueError::UnexpectedElement {
                        element: "speaking_time".into(),
                        place: "a second time in one <profile_id>",
                    });
                }
                speaking_time = Some(read_speaking_time(reader)?);
            }
            Event::Empty(e) if e.name().as_ref() == b"speaking_time" => {
                return Err(DialogueError::InvalidTime {
                    field: format!("response.profile_id[{index}].speaking_time"),
                    value: String::new(),
                });
            }
            Event::Start(e) if e.name().as_ref() == b"profile_id" => {
                return Err(DialogueError::UnexpectedElement {
                    element: "profile_id".into(),
                    place: "inside another <profile_id>",
                });
            }
            // Forward compatibility: newer recorders may annotate a piece.
            Event::Start(e) => {
                let end = e.to_end().into_owned();
                reader
                    .read_to_end(end.name())
                    .map_err(|err| DialogueError::Xml(err.to_string()))?;
            }
            Event::Empty(_) | Event::Comment(_) | Event::PI(_) => {}
            Event::End(_) => break,
            Event::Eof => return Err(DialogueError::Xml("<profile_id> is not closed".into())),
            Event::Decl(_) | Event::DocType(_) => {
                return Err(DialogueError::Xml("declaration inside <profile_id>".into()));
            }
        }
    }
    let speaking_time = speaking_time.ok_or(DialogueError::MissingSpeakingTime { index })?;
    if parse_seconds(&speaking_time).is_none() {
        return Err(DialogueError::InvalidTime {
            field: format!("response.profile_id[{index}].speaking_time"),
            value: speaking_time,
        });
    }
    let mut text = text.trim().to_owned();
    truncate_chars(&mut text, MAX_PIECE_CHARS);
    Ok(Piece {
        profile_id,
        text,
        speaking_time,
    })
}

/// Reads the text of `<speaking_time>` after its start tag, up to its end tag.
fn read_speaking_time(reader: &mut Reader<&[u8]>) -> Result<String, DialogueError> {
    let mut value = String::new();
    loop {
        match read(reader)? {
            Event::Text(t) => value.push_str(&unescape(&t)?),
            Event::CData(c) => {
                value.push_str(&c.decode().map_err(|e| DialogueError::Xml(e.to_string()))?)
            }
            Event::End(_) => return Ok(value.trim().to_owned()),
            Event::Comment(_) | Event::PI(_) => {}
            Event::Start(e) | Event::Empty(e) => {
                return Err(DialogueError::UnexpectedElement {
                    element: element_name(&e),
                    place: "inside <speaking_time>",
                });
            }
            Event::Eof => {
                return Err(DialogueError::Xml("<speaking_time> is not closed".into()));
            }
            Event::Decl(_) | Event::DocType(_) => {
                return Err(DialogueError::Xml(
                    "declaration inside <speaking_time>".into(),
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: &str = "52e6b438-f2a7-4269-8651-0c5ca6a3a450";
    const B: &str = "128b2f33-d23f-4892-8181-95315d9dc9f8";

    fn piece(id: &str, text: &str, time: &str) -> Piece {
        Piece::new(id, text, time)
    }

    fn turn(pieces: &[(&str, &str, &str)]) -> Turn {
        Turn {
            pieces: pieces.iter().map(|(i, t, s)| piece(i, t, s)).collect(),
        }
    }

    /// Parses `xml` and compares with the expected turn or error.
    fn check(xml: &str, expected: Result<Turn, DialogueError>) {
        assert_eq!(Turn::from_xml(xml), expected, "parsing {xml:?}");
    }

    #[test]
    fn from_xml_accepts_the_recorders_turns() {
        let one = format!(
            r#"<response><profile_id value="{A}">i like football<speaking_time>2.051</speaking_time></profile_id></response>"#
        );
        check(&one, Ok(turn(&[(A, "i like football", "2.051")])));
        let two = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
            <!-- pretty-printed -->
            <response>
              <profile_id value="{A}">ciao<speaking_time> 1.5 </speaking_time></profile_id>
              <profile_id value="{B}"><speaking_time>0</speaking_time></profile_id>
            </response>
            "#
        );
        check(&two, Ok(turn(&[(A, "ciao", "1.5"), (B, "", "0")])));
        // Escapes and character references both ways; text after the time is kept too.
        let escaped = format!(
            r#"<response><profile_id value="{A}">a &lt;b&gt; &amp; &quot;c&quot; &#233;t&#xE9;<speaking_time>1</speaking_time> fin</profile_id></response>"#
        );
        check(&escaped, Ok(turn(&[(A, "a <b> & \"c\" été fin", "1")])));
        let cdata = format!(
            r#"<response><profile_id value="{A}"><![CDATA[x < y]]><speaking_time>1</speaking_time></profile_id></response>"#
        );
        check(&cdata, Ok(turn(&[(A, "x < y", "1")])));
        // Unknown annotations of a piece are skipped.
        let annotated = format!(
            r#"<response><profile_id value="{A}">hi<confidence><x>0.9</x></confidence><speaking_time>1</speaking_time><lang/></profile_id></response>"#
        );
        check(&annotated, Ok(turn(&[(A, "hi", "1")])));
        let unicode = format!(
            r#"<response><profile_id value="{A}">perché 日本語 🙂<speaking_time>3.2</speaking_time></profile_id></response>"#
        );
        check(&unicode, Ok(turn(&[(A, "perché 日本語 🙂", "3.2")])));
    }

    #[test]
    fn from_xml_rejects_malformed_turns_with_a_typed_error() {
        let p = |inner: &str| {
            format!(r#"<response><profile_id value="{A}">{inner}</profile_id></response>"#)
        };
        let xml_error = |xml: &str| match Turn::from_xml(xml) {
            Err(DialogueError::Xml(_)) => {}
            other => panic!("{xml:?} gave {other:?}, expected an Xml error"),
        };
        for bad in [
            "",
            "i like football",
            "<response>",
            "<response><profile_id value=\"x\">hi",
            "<response></profile_id>",
            "<response></response><response></response>",
            "<response></response>trailing",
            "<response>loose text</response>",
            "<response><profile_id value=\"x\">&unknown;<speaking_time>1</speaking_time></profile_id></response>",
            "<response><profile_id value=\"x\" value=\"y\"><speaking_time>1</speaking_time></profile_id></response>",
        ] {
            xml_error(bad);
        }
        check(
            "<turn></turn>",
            Err(DialogueError::WrongRoot("turn".into())),
        );
        check("<html/>", Err(DialogueError::WrongRoot("html".into())));
        check("<response></response>", Err(DialogueError::EmptyTurn));
        check("<response/>", Err(DialogueError::EmptyTurn));
        check(
            "<response><profile_id>hi<speaking_time>1</speaking_time></profile_id></response>",
            Err(DialogueError::MissingProfileId { index: 0 }),
        );
        check(
            "<response><profile_id value=\" \">hi<speaking_time>1</speaking_time></profile_id></response>",
            Err(DialogueError::MissingProfileId { index: 0 }),
        );
        check(
            &p("hi"),
            Err(DialogueError::MissingSpeakingTime { index: 0 }),
        );
        check(
            &format!("<response><profile_id value=\"{A}\"/></response>"),
            Err(DialogueError::MissingSpeakingTime { index: 0 }),
        );
        for time in ["-1", "abc", "", "NaN", "inf", "1,5"] {
            let xml = p(&format!("hi<speaking_time>{time}</speaking_time>"));
            check(
                &xml,
                Err(DialogueError::InvalidTime {
                    field: "response.profile_id[0].speaking_time".into(),
                    value: time.into(),
                }),
            );
        }
        check(
            &p("<speaking_time/>"),
            Err(DialogueError::InvalidTime {
                field: "response.profile_id[0].speaking_time".into(),
                value: String::new(),
            }),
        );
        check(
            &p("<speaking_time>1</speaking_time><speaking_time>2</speaking_time>"),
            Err(DialogueError::UnexpectedElement {
                element: "speaking_time".into(),
                place: "a second time in one <profile_id>",
            }),
        );
        check(
            &p("<speaking_time><b>1</b></speaking_time>"),
            Err(DialogueError::UnexpectedElement {
                element: "b".into(),
                place: "inside <speaking_time>",
            }),
        );
        check(
            "<response><piece/></response>",
            Err(DialogueError::UnexpectedElement {
                element: "piece".into(),
                place: "inside <response>",
            }),
        );
    }

    #[test]
    fn to_xml_writes_what_from_xml_reads_escaping_markup() {
        let t = turn(&[
            (A, "a <b> & \"c\" 'd' été", "2.051"),
            ("id\"<&>", "", "0"),
            (B, "日本語 🙂", "3.2"),
        ]);
        let xml = t.to_xml();
        assert!(xml.starts_with(&format!(
            r#"<response><profile_id value="{A}">a &lt;b&gt; &amp; &quot;c&quot; &apos;d&apos; été<speaking_time>2.051</speaking_time></profile_id>"#
        )), "{xml}");
        assert!(xml.contains(r#"value="id&quot;&lt;&amp;&gt;""#), "{xml}");
        assert_eq!(Turn::from_xml(&xml), Ok(t));
    }

    #[test]
    fn long_texts_are_cut_to_512_characters_at_a_char_boundary() {
        let long: String = "é".repeat(600);
        let xml = format!(
            r#"<response><profile_id value="{A}">{long}<speaking_time>1</speaking_time></profile_id></response>"#
        );
        let parsed = Turn::from_xml(&xml).expect("valid turn");
        assert_eq!(parsed.pieces[0].text, "é".repeat(MAX_PIECE_CHARS));
        assert_eq!(
            Piece::new(A, "🙂".repeat(513), "1").text.chars().count(),
            512
        );
        assert_eq!(Piece::new(A, "short", "1").text, "short");
    }

    #[test]
    fn number_of_words_counts_whitespace_separated_words() {
        for (text, n) in [
            ("", 0),
            ("   ", 0),
            ("one", 1),
            ("i like  football", 3),
            (" a\tb\nc ", 3),
            ("perché 日本語", 2),
        ] {
            assert_eq!(piece(A, text, "1").number_of_words(), n, "{text:?}");
        }
    }

    #[test]
    fn merge_joins_consecutive_pieces_of_one_speaker() {
        let check_merge = |input: Turn, expected: Turn| {
            assert_eq!(input.merge_consecutive(), Ok(expected), "merging {input:?}");
        };
        check_merge(
            turn(&[
                (A, "i like", "2.051"),
                (A, "football", "0.82"),
                (B, "me too", "1"),
            ]),
            turn(&[(A, "i like football", "2.871"), (B, "me too", "1")]),
        );
        check_merge(
            turn(&[(A, "a", "1.5"), (A, "b", "1.5"), (A, "c", "7")]),
            turn(&[(A, "a b c", "10.0")]),
        );
        check_merge(
            turn(&[(A, "", "0.1"), (A, "x", "0.2"), (A, "", "0.3")]),
            turn(&[(A, "x", "0.6")]),
        );
        // Not consecutive: nothing to merge.
        check_merge(
            turn(&[(A, "a", "1"), (B, "b", "2"), (A, "c", "3")]),
            turn(&[(A, "a", "1"), (B, "b", "2"), (A, "c", "3")]),
        );
        check_merge(
            turn(&[(A, "a", "1e1"), (A, "b", "0.5")]),
            turn(&[(A, "a b", "10.5")]),
        );
        check_merge(Turn::default(), Turn::default());
        let long = turn(&[(A, &"x".repeat(400), "1"), (A, &"y".repeat(400), "1")]);
        let merged = long.merge_consecutive().expect("valid times");
        assert_eq!(merged.pieces[0].text.chars().count(), MAX_PIECE_CHARS);
        assert_eq!(
            turn(&[(A, "a", "1"), (A, "b", "-1")]).merge_consecutive(),
            Err(DialogueError::InvalidTime {
                field: "speaking_time".into(),
                value: "-1".into()
            })
        );
    }

    #[test]
    fn decimal_addition_is_exact() {
        for (a, b, sum) in [
            ("2.051", "0.82", Some("2.871")),
            ("0.1", "0.2", Some("0.3")),
            ("1.5", "1.5", Some("3.0")),
            ("2", "3", Some("5")),
            (".5", "5.", Some("5.5")),
            ("9.999", "0.001", Some("10.000")),
            ("1e1", "1", None),
            ("-1", "1", None),
            ("", "1", None),
        ] {
            assert_eq!(add_decimal(a, b).as_deref(), sum, "{a} + {b}");
        }
    }

    #[test]
    fn from_seconds_writes_milliseconds() {
        assert_eq!(
            Piece::from_seconds(A, "hi", 2.0512).map(|p| p.speaking_time),
            Ok("2.051".into())
        );
        assert!(Piece::from_seconds(A, "hi", -0.5).is_err());
        assert!(Piece::from_seconds(A, "hi", f64::NAN).is_err());
    }

    #[test]
    fn client_sentences_are_told_apart() {
        let xml = format!(
            r#"  <response><profile_id value="{A}">hi<speaking_time>1</speaking_time></profile_id></response>"#
        );
        assert_eq!(
            ClientSentence::parse(&xml),
            Ok(ClientSentence::Turn(turn(&[(A, "hi", "1")])))
        );
        assert_eq!(
            ClientSentence::parse(" hello robot "),
            Ok(ClientSentence::PlainText("hello robot".into()))
        );
        assert_eq!(
            ClientSentence::parse(""),
            Ok(ClientSentence::PlainText(String::new()))
        );
        assert!(ClientSentence::parse("<response>").is_err());
        assert!(!ClientSentence::looks_like_xml("i like <b>"));
        let with_bom = format!("\u{feff}{}", xml.trim());
        assert!(ClientSentence::looks_like_xml(&with_bom));
        assert_eq!(Turn::from_xml(&with_bom), Ok(turn(&[(A, "hi", "1")])));
    }
}
