//! The column maps of a radar's files in the configuration (`columns`, `units`, `filter`, and
//! their `navigation_` forms) as a [`TableFormat`].

use super::TextMap;
use crate::error::InputError;
use registration_recording::csvio::{ColumnChoice, Quantity, TableFormat};
use registration_recording::quoted;
use toml::Spanned;

/// The maps of one file as written.
pub(super) struct Maps<'a> {
    pub columns: &'a Option<Spanned<TextMap>>,
    pub units: &'a Option<Spanned<TextMap>>,
    pub filter: &'a Option<Spanned<TextMap>>,
}

/// An error at a span of the configuration, naming a key.
pub(super) type Bad<'a> = dyn Fn(std::ops::Range<usize>, &str, String) -> InputError + 'a;

/// The format of a file of radar `name` (keys prefixed `prefix`) whose table has `quantities`.
pub(super) fn table_format(
    bad: &Bad<'_>,
    name: &str,
    prefix: &str,
    maps: Maps<'_>,
    quantities: &[Quantity],
) -> Result<TableFormat, InputError> {
    let key = |k: &str| format!("{name}.{prefix}{k}");
    let Maps {
        columns,
        units,
        filter,
    } = maps;
    let mut format = TableFormat::default();
    let find = |k: &str, what: &str, span: std::ops::Range<usize>| {
        quantities
            .iter()
            .copied()
            .find(|q| q.key() == k)
            .ok_or_else(|| {
                let allowed: Vec<&str> = quantities.iter().map(|q| q.key()).collect();
                bad(
                    span,
                    &key(what),
                    format!(
                        "unknown quantity `{}`: use {}",
                        quoted(k),
                        allowed.join(", ")
                    ),
                )
            })
    };
    fn choice(format: &mut TableFormat, q: Quantity) -> &mut ColumnChoice {
        let i = match format.columns.iter().position(|(k, _)| *k == q) {
            Some(i) => i,
            None => {
                format.columns.push((q, ColumnChoice::default()));
                format.columns.len() - 1
            }
        };
        &mut format.columns[i].1
    }
    for (k, v) in columns.iter().flat_map(|c| c.get_ref()) {
        let q = find(k, "columns", v.span())?;
        if v.get_ref().trim().is_empty() {
            return Err(bad(v.span(), &key("columns"), "empty column name".into()));
        }
        choice(&mut format, q).header = Some(v.get_ref().trim().to_string());
    }
    for (k, v) in units.iter().flat_map(|c| c.get_ref()) {
        // `angles` sets every angle of the table at once.
        let targets: Vec<Quantity> = if k == "angles" {
            quantities
                .iter()
                .copied()
                .filter(|q| q.units().iter().any(|(n, _)| *n == "rad"))
                .collect()
        } else {
            vec![find(k, "units", v.span())?]
        };
        for q in targets {
            let unit = q
                .unit_named(v.get_ref())
                .map_err(|m| bad(v.span(), &key("units"), m))?;
            choice(&mut format, q).unit = Some(unit);
        }
    }
    for (k, v) in filter.iter().flat_map(|c| c.get_ref()) {
        format
            .filter
            .push((k.clone(), v.get_ref().trim().to_string()));
    }
    Ok(format)
}
