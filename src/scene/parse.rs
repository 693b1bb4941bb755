//! TOML text → [`RawScene`], with errors that name the key path and the line.

use toml::de::{DeTable, DeValue};

use super::error::SceneError;
use super::raw::RawScene;
/// Parse scene text into a [`RawScene`]. Syntax errors become [`SceneError::Syntax`]; unknown
/// keys, wrong types and unknown names become [`SceneError::Shape`], with the dotted key path
/// recovered from the error's byte span and the 1-based line and column.
pub fn parse_raw(text: &str, file_label: &str) -> Result<RawScene, SceneError> {
    let doc = DeTable::parse(text).map_err(|e| {
        let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
        let mut message = e.message().trim().to_string();
        // Quote the offending line: the parser's own words rarely name the key.
        if let Some(src) = text.lines().nth(line - 1).map(str::trim) {
            if !src.is_empty() {
                let src: String = src.chars().take(80).collect();
                message.push_str(&format!(" (in `{src}`)"));
            }
        }
        SceneError::Syntax {
            file: file_label.to_string(),
            line,
            column,
            message,
        }
    })?;
    // A file written for another schema version fails on that first, not on the keys that
    // version may have added.
    if let Some(v) = doc.get_ref().get("version") {
        if let Some(n) = v
            .get_ref()
            .as_integer()
            .and_then(|i| i64::from_str_radix(i.as_str(), i.radix()).ok())
        {
            if n != i64::from(super::SCHEMA_VERSION) {
                return Err(SceneError::Value {
                    file: file_label.to_string(),
                    key: "version".into(),
                    value: n.to_string(),
                    rule: format!("this stir reads scene version {}", super::SCHEMA_VERSION),
                });
            }
        }
    }
    toml::from_str::<RawScene>(text).map_err(|e| {
        let span = e.span();
        let mut path = Vec::new();
        if let Some(s) = &span {
            key_path_at(doc.get_ref(), s.start, &mut path);
        }
        let (line, column) = match &span {
            Some(s) => {
                let (l, c) = line_col(text, s.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let (extra_key, message) = explain(e.message());
        // A missing or unknown key is reported as a key of the table it belongs to.
        if let Some(k) = extra_key {
            if path.last() != Some(&k) {
                path.push(k);
            }
        }
        let message = match path.first().map(String::as_str) {
            Some("measure") if path.len() == 2 && message.starts_with("unknown key") => {
                "unknown measure (known measures: drr, msd, scan, split, pdf)".to_string()
            }
            _ => message,
        };
        let message = match allowed_names(&path) {
            Some(names) if message == WANTED_STRING => format!("{message}: {names}"),
            _ => message,
        };
        let message = too_large_integer(&message, &path).unwrap_or(message);
        SceneError::Shape {
            file: file_label.to_string(),
            line,
            column,
            key: if path.is_empty() {
                "(top level)".to_string()
            } else {
                path.join(".")
            },
            message,
        }
    })
}

/// 1-based (line, column in characters) of byte offset `pos` in `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let pos = pos.min(text.len());
    let before = &text.as_bytes()[..pos];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let column = String::from_utf8_lossy(&before[line_start..])
        .chars()
        .count()
        + 1;
    (line, column)
}

/// The deepest key path whose key or value span contains byte offset `pos`.
fn key_path_at(table: &DeTable<'_>, pos: usize, path: &mut Vec<String>) {
    for (k, v) in table.iter() {
        let ks = k.span();
        let vs = v.span();
        if ks.contains(&pos) {
            path.push(k.get_ref().to_string());
            return;
        }
        if vs.contains(&pos) || (vs.start == pos && vs.is_empty()) {
            path.push(k.get_ref().to_string());
            if let DeValue::Table(t) = v.get_ref() {
                key_path_at(t, pos, path);
            }
            return;
        }
    }
    // Standard tables (`[swimmer]`) may have a value span covering only the header: look
    // for the table whose entries hold the position.
    for (k, v) in table.iter() {
        if let DeValue::Table(t) = v.get_ref() {
            let mut sub = Vec::new();
            key_path_at(t, pos, &mut sub);
            if !sub.is_empty() {
                path.push(k.get_ref().to_string());
                path.extend(sub);
                return;
            }
        }
    }
}

/// Rewrite a serde message in scene terms. Returns the key it names (for unknown and missing
/// keys, appended to the table's path) and the message.
fn explain(msg: &str) -> (Option<String>, String) {
    let msg = msg.trim();
    let ticked = |s: &str| -> Option<String> {
        let a = s.find('`')?;
        let b = s[a + 1..].find('`')? + a + 1;
        Some(s[a + 1..b].to_string())
    };
    let list = |s: &str| -> String {
        // "`a`, `b`, `c`" / "`a` or `b`" → "a, b, c"
        s.replace(" or ", ", ").replace('`', "")
    };
    if let Some(rest) = msg.strip_prefix("unknown field ") {
        let key = ticked(rest);
        let known = rest
            .split_once(", expected one of ")
            .or_else(|| rest.split_once(", expected "))
            .map(|(_, l)| list(l));
        let m = match known {
            Some(k) if rest.contains("there are no fields") => format!("unknown key ({k})"),
            Some(k) => format!("unknown key (known keys here: {k})"),
            None => "unknown key".to_string(),
        };
        return (key, m);
    }
    if let Some(rest) = msg.strip_prefix("missing field ") {
        return (ticked(rest), "missing required key".to_string());
    }
    if let Some(rest) = msg.strip_prefix("unknown variant ") {
        let val = ticked(rest).unwrap_or_default();
        let allowed = rest
            .split_once(", expected one of ")
            .or_else(|| rest.split_once(", expected "))
            .map(|(_, l)| list(l))
            .unwrap_or_default();
        return (
            None,
            format!("unknown value \"{val}\" (allowed: {allowed})"),
        );
    }
    if let Some(rest) = msg
        .strip_prefix("invalid type: ")
        .or_else(|| msg.strip_prefix("invalid value: "))
        .or_else(|| msg.strip_prefix("invalid length "))
    {
        let (found, expected) = rest.split_once(", expected ").unwrap_or((rest, ""));
        let what = if msg.starts_with("invalid length") {
            format!("wrong number of elements: found {found}")
        } else if msg.starts_with("invalid value") {
            format!("invalid value: found {found}")
        } else {
            format!("wrong type: found {found}")
        };
        return (
            None,
            format!("{what}, expected {}", expected_in_scene_terms(expected)),
        );
    }
    if msg == "wanted string or table" {
        return (None, WANTED_STRING.to_string());
    }
    (None, msg.to_string())
}

const WANTED_STRING: &str = "wrong type, expected a string";

/// An integer beyond TOML's 64 bits, which serde reports as `invalid value: found integer `N`,
/// expected an integer` (above 2⁶³ − 1) or `wrong type: found integer `N` as i128, …` (below
/// −2⁶³): said so, with the key's range where the validator cannot say it (`run.seed`).
fn too_large_integer(message: &str, path: &[String]) -> Option<String> {
    let rest = message
        .strip_prefix("invalid value: found integer `")
        .or_else(|| message.strip_prefix("wrong type: found integer `"))?;
    let (n, tail) = rest.split_once('`')?;
    if !tail.ends_with(", expected an integer") || n.parse::<f64>().is_err() {
        return None;
    }
    let range = match path.join(".").as_str() {
        "run.seed" => format!(
            "; a seed is an integer in [0, {}]",
            super::validate::MAX_SEED
        ),
        _ => String::new(),
    };
    Some(format!(
        "{n} is out of range: scene integers are TOML's, in [{}, {}] (±2⁶³){range}",
        i64::MIN,
        i64::MAX
    ))
}

/// The names a string-valued key accepts, for messages.
fn allowed_names(path: &[String]) -> Option<&'static str> {
    match path.join(".").as_str() {
        "swimmer.run.law" => Some("\"fixed\", \"exponential\" or \"infinite\""),
        "swimmer.tumble.law" => Some("\"uniform\", \"fixed_angle\" or \"mean_cosine\""),
        "domain.bc" => Some("\"unbounded\", \"periodic\" or \"antipodal\""),
        _ => None,
    }
}

/// serde's names for Rust types → what a scene author writes.
fn expected_in_scene_terms(e: &str) -> String {
    match e {
        "f64" => "a number".into(),
        "i64" | "u64" | "u32" | "usize" => "an integer".into(),
        "a string" => "a string".into(),
        "enum RunLawName" => "a string: \"fixed\", \"exponential\" or \"infinite\"".into(),
        "enum TumbleLawName" => "a string: \"uniform\", \"fixed_angle\" or \"mean_cosine\"".into(),
        "enum BcName" => "a string: \"unbounded\", \"periodic\" or \"antipodal\"".into(),
        "an array of length 2" | "a tuple of size 2" => {
            "a list of two numbers [t_min, t_max]".into()
        }
        "a tuple of size 3" => "[from, to, points]".into(),
        s if s.starts_with("struct Raw") => "a table".into(),
        s => s.to_string(),
    }
}
