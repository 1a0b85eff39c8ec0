//! The filter of `log list` as SQL, for every store: one text of the rule
//! (which column each option compares, how a peak condition reads), with the
//! store's own placeholders and table names.

use crate::filter::Filter;

/// A value bound to a placeholder.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Arg {
    Text(String),
    Real(f64),
}

/// The rows' order: by date, then start time, then test id.
pub(crate) const ORDER_BY: &str = " ORDER BY date, started_utc, test_id";

/// The `AND …` clauses selecting `filter`'s records from a table aliased `r`,
/// with the peaks in `peaks` (aliased `p`, tied to its record by
/// `same_record`), and the values they bind, in order. `placeholder` gives
/// the next placeholder (`?` or `$3`).
pub(crate) fn conditions(
    f: &Filter,
    peaks: &str,
    same_record: &str,
    mut placeholder: impl FnMut() -> String,
) -> (String, Vec<Arg>) {
    let mut sql = String::new();
    let mut args = Vec::new();
    for (col, op, v) in [
        ("seat", "=", &f.seat),
        ("pulse", "=", &f.pulse),
        ("date", ">=", &f.since),
        ("outcome", "=", &f.outcome),
    ] {
        if let Some(v) = v {
            sql.push_str(&format!(" AND r.{col} {op} {}", placeholder()));
            args.push(Arg::Text(v.clone()));
        }
    }
    for c in &f.peaks {
        let value = if c.magnitude {
            "abs(p.value_si)"
        } else {
            "p.value_si"
        };
        let (ch, kind, v) = (placeholder(), placeholder(), placeholder());
        sql.push_str(&format!(
            " AND EXISTS (SELECT 1 FROM {peaks} p WHERE {same_record} AND p.channel = {ch} AND p.kind = {kind} AND {value} {} {v})",
            c.op
        ));
        args.push(Arg::Text(c.channel.clone()));
        args.push(Arg::Text(c.kind.clone()));
        args.push(Arg::Real(c.value_si));
    }
    (sql, args)
}
