//! Reading configuration files, and resolving what a test refers to (a seat
//! preset file, a pulse file) relative to the file that names it.

use std::path::{Path, PathBuf};

use sled_pulse::{Catalog, Pulse, PulseError, Shape, Tabulated};

use crate::error::{ConfigError, Diagnostic};
use crate::test_def::{PulseRef, SeatRef};
use crate::walk::{Ctx, Table, parse_document};
use crate::{FileKind, RigConfig, SeatPreset, Source, TestConfig, builtin};

/// Reads a file to a string.
pub fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.display().to_string(),
        source,
    })
}

fn name(path: &Path) -> String {
    path.display().to_string()
}

fn diag(
    file: &str,
    line: usize,
    column: usize,
    field: &str,
    message: impl Into<String>,
) -> Diagnostic {
    Diagnostic {
        file: file.to_string(),
        line,
        column,
        field: field.to_string(),
        message: message.into(),
    }
}

/// Loads a rig file.
pub fn load_rig(path: &Path) -> Result<RigConfig, ConfigError> {
    let text = read(path)?;
    let mut rig = crate::parse_rig(&name(path), &text)?;
    // Its sensor file, relative to the rig file.
    crate::sensor::attach(&mut rig, &name(path), &text, |p| read(Path::new(p)))?;
    // A relative key file is relative to the rig file.
    if let crate::rig::KeySource::File(f) = &rig.key
        && f.is_relative()
        && !f.starts_with("~")
        && let Some(dir) = path.parent()
    {
        rig.key = crate::rig::KeySource::File(dir.join(f));
    }
    Ok(rig)
}

/// Loads a seat preset file.
pub fn load_seat(path: &Path) -> Result<SeatPreset, ConfigError> {
    crate::parse_seat(&name(path), &read(path)?)
}

/// Reads the `[uncertainty]` section of a seat preset or test file.
pub fn load_uncertainty(path: &Path) -> Result<Option<crate::UncertaintySpec>, ConfigError> {
    crate::parse_uncertainty(&name(path), &read(path)?)
}

/// Loads a test definition (ids checked against `catalog`; the seat and
/// pulse files it names are checked to exist and parse).
pub fn load_test(path: &Path, catalog: &Catalog) -> Result<TestConfig, ConfigError> {
    let text = read(path)?;
    let test = crate::parse_test(&name(path), &text, catalog)?;
    let refs = check_test_refs(path, &text, &test, catalog);
    if refs.is_empty() {
        Ok(test)
    } else {
        Err(ConfigError::Invalid(refs))
    }
}

/// Loads one pulse catalog file.
pub fn load_pulse_file(path: &Path) -> Result<Catalog, ConfigError> {
    crate::parse_pulses(&name(path), &read(path)?)
}

/// Loads every `*.toml` of a directory (a lab's own pulses), in name order.
pub fn load_catalog_dir(dir: &Path) -> Result<Catalog, ConfigError> {
    let entries = std::fs::read_dir(dir).map_err(|source| ConfigError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    let mut all = Catalog::new();
    let mut diags = Vec::new();
    for f in files {
        let text = read(&f)?;
        match crate::parse_pulses(&name(&f), &text) {
            Ok(c) => merge(&mut all, c, &name(&f), &text, &mut diags),
            Err(ConfigError::Invalid(d)) => diags.extend(d),
            Err(e) => return Err(e),
        }
    }
    if diags.is_empty() {
        Ok(all)
    } else {
        Err(ConfigError::Invalid(diags))
    }
}

/// Adds `more` to `all`, reporting ids defined twice at their line in `file`.
fn merge(all: &mut Catalog, more: Catalog, file: &str, text: &str, diags: &mut Vec<Diagnostic>) {
    for p in more.pulses() {
        if all.get(&p.id).is_some() {
            let needle = format!("\"{}\"", p.id);
            let (line, col) = text
                .lines()
                .enumerate()
                .find_map(|(i, l)| l.find(&needle).map(|c| (i + 1, c + 1)))
                .unwrap_or((1, 1));
            diags.push(diag(
                file,
                line,
                col,
                "pulse.id",
                format!(
                    "`{}` is already in the catalog (shipped or in another file)",
                    p.id
                ),
            ));
        } else if let Err(e) = all.add(p.clone()) {
            diags.push(diag(file, 1, 1, "pulse", e.to_string()));
        }
    }
    for f in more.fig3_entries() {
        if let Err(e) = all.set_fig3(f.clone()) {
            diags.push(diag(file, 1, 1, "family", e.to_string()));
        }
    }
}

/// The shipped catalog plus, if given, a lab's own pulse directory.
pub fn catalog_with(dir: Option<&Path>) -> Result<Catalog, ConfigError> {
    let mut all = builtin::catalog()?;
    if let Some(d) = dir {
        let lab = load_catalog_dir(d)?;
        let mut diags = Vec::new();
        for p in lab.pulses() {
            if all.get(&p.id).is_some() {
                diags.push(diag(
                    &d.display().to_string(),
                    1,
                    1,
                    "pulse.id",
                    format!(
                        "`{}` is a shipped pulse; give the lab's pulse its own id",
                        p.id
                    ),
                ));
            }
        }
        if !diags.is_empty() {
            return Err(ConfigError::Invalid(diags));
        }
        all.extend(lab).map_err(|e| {
            ConfigError::Invalid(vec![diag(
                &d.display().to_string(),
                1,
                1,
                "",
                e.to_string(),
            )])
        })?;
    }
    Ok(all)
}

/// Resolves a pulse reference: a catalog id, a `.csv` table, or a `.toml`
/// pulse file (`file.toml` with one pulse, or `file.toml#id`), paths
/// relative to `base_dir`.
pub fn resolve_pulse(
    reference: &str,
    catalog: &Catalog,
    base_dir: &Path,
) -> Result<Pulse, ConfigError> {
    match PulseRef::from_text(reference) {
        PulseRef::Catalog(id) => Ok(catalog.resolve(&id)?),
        PulseRef::File(f) => {
            let (file, pick) = match f.split_once('#') {
                Some((a, b)) => (a.to_string(), Some(b.to_string())),
                None => (f.clone(), None),
            };
            let path = if base_dir == Path::new("") || base_dir == Path::new(".") {
                PathBuf::from(&file)
            } else {
                base_dir.join(&file)
            };
            let text = read(&path)?;
            let shown = name(&path);
            if file.ends_with(".csv") {
                return match Tabulated::from_csv(&text) {
                    Ok(t) => Ok(Pulse::from_shape(
                        format!("file:{file}"),
                        format!("tabulated pulse from {file}"),
                        Shape::Tabulated(t),
                    )),
                    Err(PulseError::Csv { line, reason }) => Err(ConfigError::Invalid(vec![diag(
                        &shown, line, 1, "", reason,
                    )])),
                    Err(e) => Err(ConfigError::Invalid(vec![diag(
                        &shown,
                        1,
                        1,
                        "",
                        e.to_string(),
                    )])),
                };
            }
            let cat = crate::parse_pulses(&shown, &text)?;
            match (pick, cat.pulses()) {
                (Some(id), _) => cat.get(&id).cloned().ok_or_else(|| {
                    ConfigError::Invalid(vec![diag(
                        &shown,
                        1,
                        1,
                        "pulse",
                        format!("no pulse `{id}` in this file"),
                    )])
                }),
                (None, [one]) => Ok(one.clone()),
                (None, many) => Err(ConfigError::Invalid(vec![diag(
                    &shown,
                    1,
                    1,
                    "pulse",
                    format!(
                        "the file holds {} pulses; name one as `{file}#ID`",
                        many.len()
                    ),
                )])),
            }
        }
    }
}

/// Resolves a test's seat preset (a built-in column or a file relative to
/// `base_dir`), without the test's overrides.
pub fn resolve_seat(seat: &SeatRef, base_dir: &Path) -> Result<SeatPreset, ConfigError> {
    match seat {
        SeatRef::Builtin(col) => {
            let letter = match col {
                sled_model::table2::Column::A => "A",
                sled_model::table2::Column::B => "B",
                sled_model::table2::Column::C => "C",
            };
            builtin::seat_preset(letter)
        }
        SeatRef::File(f) => load_seat(&base_dir.join(f)),
    }
}

/// Line and column of a field's value, for messages about what a value refers to.
fn field_location(src: &Source, table: &'static str, key: &'static str) -> (usize, usize) {
    let mut ctx = Ctx::new(src);
    let Some(doc) = parse_document(src, &mut ctx) else {
        return (1, 1);
    };
    let mut root = Table::root(&doc);
    let span = root
        .opt_table(&mut ctx, table)
        .map(|mut t| t.span_of(key))
        .unwrap_or(0..0);
    src.line_col(span.start)
}

/// Checks that the seat and pulse files a test names exist and parse.
fn check_test_refs(
    path: &Path,
    text: &str,
    test: &TestConfig,
    catalog: &Catalog,
) -> Vec<Diagnostic> {
    let base = path.parent().unwrap_or(Path::new("."));
    let src = Source::new(name(path), text);
    let mut out = Vec::new();
    let report = |key: &'static str, what: &str, err: ConfigError, out: &mut Vec<Diagnostic>| {
        let (line, col) = field_location(&src, "test", key);
        let (summary, inner) = match err {
            ConfigError::Io { path, source } => {
                (format!("cannot read {what} `{path}`: {source}"), Vec::new())
            }
            ConfigError::Invalid(d) => (
                format!("{what} has {} problem(s), listed below", d.len()),
                d,
            ),
            e @ (ConfigError::Pulse(_) | ConfigError::Key { .. }) => {
                (format!("{what}: {e}"), Vec::new())
            }
        };
        out.push(diag(src.name(), line, col, &format!("test.{key}"), summary));
        out.extend(inner);
    };
    match resolve_seat(&test.seat, base) {
        Err(e) => report("seat", "the seat preset file", e, &mut out),
        // The seat's and the test's `[uncertainty]` must hold the value
        // the prediction uses, which only the two together say.
        Ok(seat) => {
            if let Ok((params, scenario)) = test.model_inputs(&seat)
                && let Err(ConfigError::Invalid(d)) =
                    crate::uncertainty::resolve(&params, &scenario, &test.uncertainty_layers(&seat))
            {
                out.extend(d);
            }
        }
    }
    if let PulseRef::File(f) = &test.pulse
        && let Err(e) = resolve_pulse(f, catalog, base)
    {
        report("pulse", "the pulse file", e, &mut out);
    }
    out
}

/// Checks a file of any kind (TOML configuration or a `.csv` pulse),
/// reporting all of its problems, and for a test also the files it names.
pub fn check_file(path: &Path, catalog: &Catalog) -> Result<FileKind, ConfigError> {
    let text = read(path)?;
    let shown = name(path);
    if path.extension().is_some_and(|x| x == "csv") {
        return match Tabulated::from_csv(&text) {
            Ok(_) => Ok(FileKind::PulseTable),
            Err(PulseError::Csv { line, reason }) => Err(ConfigError::Invalid(vec![diag(
                &shown, line, 1, "", reason,
            )])),
            Err(e) => Err(ConfigError::Invalid(vec![diag(
                &shown,
                1,
                1,
                "",
                e.to_string(),
            )])),
        };
    }
    let kind = crate::check(&shown, &text, catalog)?;
    if kind == FileKind::Rig {
        // And the sensor file it names.
        load_rig(path)?;
    }
    if kind == FileKind::Test {
        let test = crate::parse_test(&shown, &text, catalog)?;
        let refs = check_test_refs(path, &text, &test, catalog);
        if !refs.is_empty() {
            return Err(ConfigError::Invalid(refs));
        }
    }
    Ok(kind)
}
