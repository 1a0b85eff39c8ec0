//! How messages name things: a TOML value's type, the nearest known key (a suggestion for a
//! misspelt one), a list of options, and a number with no noise digits.

use toml::de::DeValue;

pub(super) fn type_name(v: &DeValue<'_>) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

fn levenshtein(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The known name closest to `key`, if close enough to be a typo.
pub fn suggest<'k>(key: &str, known: &[&'k str]) -> Option<&'k str> {
    let lower = key.to_ascii_lowercase();
    // Ties go to the name of the nearest length, then alphabetically.
    known
        .iter()
        .map(|k| {
            (
                levenshtein(&lower, &k.to_ascii_lowercase()),
                k.len().abs_diff(key.len()),
                *k,
            )
        })
        .filter(|(d, _, k)| *d <= 2.max(k.len() / 4))
        .min()
        .map(|(_, _, k)| k)
}

/// `` `a`, `b` or `c` ``.
pub fn quote_list(items: &[&str]) -> String {
    let q: Vec<String> = items.iter().map(|s| format!("`{s}`")).collect();
    match q.len() {
        0 => "nothing".into(),
        1 => q[0].clone(),
        n => format!("{} or {}", q[..n - 1].join(", "), q[n - 1]),
    }
}

/// A number for messages: up to 6 significant digits, no trailing zeros.
pub fn fmt_num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let mag = x.abs().log10().floor() as i32;
    let decimals = (5 - mag).clamp(0, 9) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        assert_eq!(
            suggest("strok", &["stroke", "max_velocity"]),
            Some("stroke")
        );
        assert_eq!(suggest("Stroke", &["stroke"]), Some("stroke"));
        assert_eq!(suggest("zzz", &["stroke"]), None);
    }

    #[test]
    fn numbers_for_messages() {
        assert_eq!(fmt_num(0.2), "0.2");
        assert_eq!(fmt_num(5660.0), "5660");
        assert_eq!(fmt_num(1.0 / 3.0), "0.333333");
    }
}
