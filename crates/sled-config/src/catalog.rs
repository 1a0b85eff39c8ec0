//! The rig file's `[catalog]` section: where the catalog of its records is kept.
//!
//! ```toml
//! [catalog]
//! url = "postgres://sled@db.lab/sledctl"   # a PostgreSQL server (postgresql:// too)
//! ```
//!
//! Without the section the catalog is the SQLite file beside the records
//! (`<dir>/catalog.sqlite`). The URL is checked here only for what it must be
//! (a `postgres://` or `postgresql://` URL, with no spaces); the client reads
//! the rest of it when it connects. [`check_url`] is the one rule, also used
//! by `sledctl log list|index --catalog URL`.

use crate::walk::{Ctx, Table};

/// The `[catalog]` section.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CatalogSection {
    /// The PostgreSQL server's URL, as written; `None`: SQLite beside the records.
    pub url: Option<String>,
}

/// The URL schemes of a PostgreSQL catalog.
pub const SCHEMES: [&str; 2] = ["postgres://", "postgresql://"];

/// Whether `url` can name a catalog server, and why not.
pub fn check_url(url: &str) -> Result<(), String> {
    let Some(rest) = SCHEMES.iter().find_map(|s| url.strip_prefix(s)) else {
        return Err(format!(
            "`{url}` is not a PostgreSQL URL: expected `postgres://[USER[:PASSWORD]@]HOST[:PORT]/DATABASE` (or `postgresql://…`)"
        ));
    };
    if url.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(format!(
            "`{url}` has a space or control character: write it as one URL (percent-encode a space as %20)"
        ));
    }
    if rest.is_empty() {
        return Err(format!(
            "`{url}` names no server or database: expected e.g. `postgres://sled@db.lab/sledctl`"
        ));
    }
    Ok(())
}

/// Reads `[catalog]` (absent: the default).
pub(crate) fn parse(t: Option<Table<'_, '_>>, ctx: &mut Ctx<'_>) -> CatalogSection {
    let Some(mut t) = t else {
        return CatalogSection::default();
    };
    let url = t.opt_string(ctx, "url");
    if let Some(u) = &url
        && let Err(why) = check_url(&u.value)
    {
        ctx.error(&u.span, &t.field("url"), why);
    }
    t.finish(ctx);
    CatalogSection {
        url: url.map(|u| u.value),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_are_postgres_urls_without_spaces() {
        for ok in [
            "postgres://sled@db.lab/sledctl",
            "postgresql://sled:secret@127.0.0.1:5433/sledctl",
            "postgresql:///sledctl?host=/run/postgresql",
        ] {
            assert_eq!(check_url(ok), Ok(()), "{ok}");
        }
        for (bad, why) in [
            ("mysql://db/x", "is not a PostgreSQL URL"),
            ("db.lab/sledctl", "is not a PostgreSQL URL"),
            ("postgres://", "names no server"),
            ("postgres://db lab/x", "space"),
        ] {
            let e = check_url(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn a_bad_url_in_a_rig_file_is_located() {
        let rig = crate::builtin::file("rig-config/rigs/mock.toml").unwrap();
        let text = format!("{rig}\n[catalog]\nurl = \"mysql://db/x\"\n");
        let e = crate::parse_rig("rig.toml", &text).unwrap_err().to_string();
        let line = text.lines().count();
        assert!(
            e.contains(&format!("rig.toml:{line}:"))
                && e.contains("catalog.url")
                && e.contains("is not a PostgreSQL URL"),
            "{e}"
        );
        let good = format!("{rig}\n[catalog]\nurl = \"postgres://sled@db.lab/sledctl\"\n");
        let r = crate::parse_rig("rig.toml", &good).unwrap();
        assert_eq!(
            r.catalog.url.as_deref(),
            Some("postgres://sled@db.lab/sledctl")
        );
        assert_eq!(crate::parse_rig("rig.toml", rig).unwrap().catalog.url, None);
        // An unknown key is refused like everywhere else.
        let typo = format!("{rig}\n[catalog]\nurll = \"postgres://db/x\"\n");
        assert!(crate::parse_rig("rig.toml", &typo).is_err());
    }
}
