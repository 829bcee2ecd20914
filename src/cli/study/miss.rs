//! The miss at a range (`dispersion --miss FILE.toml`): a linear map from
//! the rocket's disturbances at the exit to the point of impact, supplied
//! by the designer from their own exterior-ballistics tables, applied to
//! every launch of a dispersion.
//!
//! The map file holds the range `R` (metres, or a length with its unit),
//! the columns (quantities of the dispersion, each with the unit its
//! coefficients are written per: `"exit_rocket_pitch [mrad]"`), the exit
//! values the aim point is computed for (`nominal`, in the columns' units;
//! 0 where omitted) and a table `[miss]` with two rows of coefficients,
//! `range` (along the line of fire, + beyond the aim point) and
//! `deflection` (across it), in the table's `unit`: a length at the range
//! (`m`), or an angle seen from the launcher (`mil`, `mrad`), turned into
//! metres at the range as `R` times the angle. Each launch's miss is
//!
//! ```text
//! miss_i = sum_j M_ij (x_j - nominal_j)        (i = range, deflection)
//! ```
//!
//! in metres, and in mils (6400 to the turn) as the angle it subtends
//! from the launcher, `miss / R`. Of the misses of all launches:
//!
//! - the **bias**: the mean point of impact (MPI) relative to the aim point;
//! - the **random part**: the sample covariance about the MPI (`n - 1`), the
//!   sigmas along its principal axes, the shares of the launches inside the
//!   1 and 2 sigma ellipses;
//! - the **CEP** (circular error probable), the radius of the circle about
//!   the MPI that holds half of the impacts, twice: the median of the
//!   launches' distances from the MPI (empirical), and the CEP of the
//!   normal distribution with the fitted covariance, `P(R <= c) = 1/2` for
//!   `R^2 = s1^2 Z1^2 + s2^2 Z2^2`, solved by bisection on the exact
//!   probability written as an integral over the direction (adaptive
//!   Simpson; no approximation formula: for a circular normal it gives
//!   `s sqrt(2 ln 2) = 1.1774 s`, for a degenerate one the median of `|N|`,
//!   `0.67449 s1`). The common approximation `0.5887 (s1 + s2)` is written
//!   beside them in `miss.json`, named as such.
//!
//! Every error of the file names it with the line and column.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use codegen::spec::units::{parse_unit, value_in, Unit};
use toml::de::DeValue;

use super::quantity::Quantity;
use super::scatter::toml_number;
use super::{cell, num};
use crate::cli::params::did_you_mean;
use crate::cli::toml_file;

/// Radians of one mil (NATO: 6400 to the turn).
pub const MIL: f64 = std::f64::consts::TAU / 6400.0;

/// The names of the map's two rows, in order: along the line of fire and
/// across it.
pub const ROWS: [&str; 2] = ["range", "deflection"];

/// One column of the map: a quantity of the dispersion.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The index of the quantity among the dispersion's.
    pub quantity: usize,
    /// Its key.
    pub key: String,
    /// The unit the file writes its coefficients per (the quantity's own
    /// unit if none is given).
    pub unit: String,
    /// One of the quantity's unit in the column's unit.
    pub scale: f64,
}

/// A map from the exit quantities to the miss at a range, read and
/// checked ([`read`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// The file it was read from, for the outputs.
    pub file: String,
    /// The range \[m\].
    pub range: f64,
    /// The columns.
    pub columns: Vec<Column>,
    /// The exit values of the aim point, in the quantities' units.
    pub nominal: Vec<f64>,
    /// The unit of the rows as written.
    pub unit: String,
    /// The coefficients as written (row, column).
    pub written: [Vec<f64>; 2],
    /// Metres of miss per one of the quantity's unit (row, column).
    pub metres: [Vec<f64>; 2],
}

impl Map {
    /// The miss `(range, deflection)` in metres of one launch whose
    /// quantities are `values` (in the dispersion's order); NaN where a
    /// quantity the map reads is.
    pub fn miss(&self, values: &[f64]) -> (f64, f64) {
        let row = |i: usize| {
            self.columns
                .iter()
                .zip(&self.nominal)
                .zip(&self.metres[i])
                .map(|((c, x0), m)| m * (values[c.quantity] - x0))
                .sum::<f64>()
        };
        (row(0), row(1))
    }
}

/// Reads the map file at `path` for a dispersion of `quantities`.
pub fn read(path: &Path, quantities: &[Quantity]) -> Result<Map> {
    let file = path.display().to_string();
    let text =
        std::fs::read_to_string(path).with_context(|| format!("--miss: cannot read `{file}`"))?;
    parse(&text, &file, quantities)
}

/// The factor that turns one `from` into `to` (both units' texts, empty
/// for a pure number), or why they do not measure the same thing.
fn factor(from: &str, to: &str) -> std::result::Result<f64, String> {
    let unit = |t: &str| parse_unit(t).map_err(|e| format!("`{t}` is not a unit: {}", e.message));
    let (a, b) = (unit(from)?, unit(to)?);
    if a.dim != b.dim || a.angle != b.angle {
        return Err(format!(
            "`{to}` is {}, but the quantity is in `{from}`, {}",
            what(&b, to),
            what(&a, from)
        ));
    }
    Ok(a.scale / b.scale)
}

fn what(u: &Unit, text: &str) -> String {
    if text.trim().is_empty() {
        "a pure number".to_string()
    } else {
        u.describe()
    }
}

/// Parses the text of a map file named `file` (see the module docs).
pub fn parse(text: &str, file: &str, quantities: &[Quantity]) -> Result<Map> {
    let at = |offset: usize| toml_file::place(file, text, offset);
    let root = toml_file::parse(text, file)?;
    let root = root.get_ref();
    for (k, v) in root.iter() {
        if !matches!(&**k.get_ref(), "range" | "columns" | "nominal" | "miss") {
            bail!(
                "{}: unknown key `{}` (a miss map has `range`, `columns`, `nominal` and a \
                 table `[miss]`)",
                at(v.span().start),
                k.get_ref()
            );
        }
    }
    let top = at(0);
    // The range: a length, > 0.
    let range_v = root.get("range").ok_or_else(|| {
        anyhow!("{top}: missing `range`, the range of the miss (such as `range = \"4 km\"`)")
    })?;
    let here = at(range_v.span().start);
    let range = match range_v.get_ref() {
        DeValue::String(s) => value_in(s, "m").map_err(|e| anyhow!("{here}: `range`: {e}"))?,
        other => toml_number(other)
            .ok_or_else(|| anyhow!("{here}: `range` must be a length (metres, or \"4 km\")"))?,
    };
    if !(range.is_finite() && range > 0.0) {
        bail!("{here}: `range` must be a finite length > 0, found {range} m");
    }
    // The columns: quantities of the dispersion, each with its unit.
    let cols_v = root.get("columns").ok_or_else(|| {
        anyhow!(
            "{top}: missing `columns`, the exit quantities the coefficients multiply (such as \
             `columns = [\"exit_rocket_pitch [mrad]\", \"exit_speed [m/s]\"]`)"
        )
    })?;
    let DeValue::Array(cols) = cols_v.get_ref() else {
        bail!(
            "{}: `columns` must be an array of quantities' names",
            at(cols_v.span().start)
        );
    };
    if cols.is_empty() {
        bail!("{}: `columns` is empty", at(cols_v.span().start));
    }
    let keys: Vec<&str> = quantities.iter().map(|q| q.key.as_str()).collect();
    let mut columns: Vec<Column> = Vec::new();
    for c in cols.iter() {
        let here = at(c.span().start);
        let DeValue::String(s) = c.get_ref() else {
            bail!("{here}: a column is a quantity's name, optionally with a unit: \"NAME [UNIT]\"");
        };
        let (name, unit) = match s.split_once('[') {
            Some((n, rest)) => {
                let Some(u) = rest.trim_end().strip_suffix(']') else {
                    bail!("{here}: `{s}`: expected \"NAME [UNIT]\", the `[` is not closed");
                };
                (n.trim(), Some(u.trim()))
            }
            None => (s.trim(), None),
        };
        let Some(k) = quantities.iter().position(|q| q.key == name) else {
            bail!(
                "{here}: `{name}` is not a quantity of this dispersion{}; its quantities: {} \
                 (`--quantity` chooses them)",
                did_you_mean(name, &keys),
                keys.join(", ")
            );
        };
        if columns.iter().any(|c| c.quantity == k) {
            bail!("{here}: `{name}` is given twice");
        }
        let q = &quantities[k];
        // Without a unit, the quantity's own (whatever its text).
        let scale = match unit {
            Some(u) => factor(&q.unit, u).map_err(|e| anyhow!("{here}: `{name}`: {e}"))?,
            None => 1.0,
        };
        let unit = unit.unwrap_or(&q.unit).to_string();
        columns.push(Column {
            quantity: k,
            key: name.to_string(),
            unit,
            scale,
        });
    }
    let n = columns.len();
    // A row of numbers, one per column; `strings` allows a number with a
    // unit, converted to its column's.
    let numbers = |key: &str, v: &toml::Spanned<DeValue<'_>>, strings: bool| -> Result<Vec<f64>> {
        let here = at(v.span().start);
        let DeValue::Array(a) = v.get_ref() else {
            bail!("{here}: `{key}` must be an array of {n} numbers, one per column");
        };
        if a.len() != n {
            bail!(
                "{here}: `{key}` has {} numbers, but there are {n} columns ({}): one per column",
                a.len(),
                columns
                    .iter()
                    .map(|c| c.key.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        let mut out = Vec::with_capacity(n);
        for (x, c) in a.iter().zip(&columns) {
            let here = at(x.span().start);
            let value = match x.get_ref() {
                DeValue::String(s) if strings => {
                    value_in(s, &c.unit).map_err(|e| anyhow!("{here}: `{key}`: {e}"))?
                }
                other => toml_number(other).ok_or_else(|| {
                    anyhow!(
                        "{here}: `{key}`: expected a number{} for `{}`",
                        if strings {
                            format!(" (in `{}`, or with a unit)", c.unit)
                        } else {
                            String::new()
                        },
                        c.key
                    )
                })?,
            };
            if !value.is_finite() {
                bail!("{here}: `{key}`: the number for `{}` is not finite", c.key);
            }
            out.push(value);
        }
        Ok(out)
    };
    let nominal = match root.get("nominal") {
        Some(v) => numbers("nominal", v, true)?
            .iter()
            .zip(&columns)
            .map(|(x, c)| x / c.scale)
            .collect(),
        None => vec![0.0; n],
    };
    // The rows.
    let miss_v = root.get("miss").ok_or_else(|| {
        anyhow!(
            "{top}: missing the table `[miss]` with the rows `range` and `deflection` (the miss \
             per one of each column's unit)"
        )
    })?;
    let DeValue::Table(miss) = miss_v.get_ref() else {
        bail!(
            "{}: `miss` must be a table with the rows `range` and `deflection`",
            at(miss_v.span().start)
        );
    };
    for (k, v) in miss.iter() {
        if !matches!(&**k.get_ref(), "unit" | "range" | "deflection") {
            bail!(
                "{}: unknown key `{}` in `[miss]` (expected `unit`, `range` and `deflection`)",
                at(v.span().start),
                k.get_ref()
            );
        }
    }
    let (unit, to_metres) = match miss.get("unit") {
        None => ("m".to_string(), 1.0),
        Some(v) => {
            let here = at(v.span().start);
            let DeValue::String(s) = v.get_ref() else {
                bail!("{here}: `unit` must be a unit's text, such as \"m\" or \"mil\"");
            };
            let u = parse_unit(s).map_err(|e| anyhow!("{here}: `unit`: {}", e.message))?;
            let length = parse_unit("m").map_err(|e| anyhow!("{}", e.message))?;
            let angle = parse_unit("rad").map_err(|e| anyhow!("{}", e.message))?;
            let k = if u.dim == length.dim && u.angle == length.angle {
                u.scale
            } else if u.dim == angle.dim && u.angle == angle.angle {
                // An angle seen from the launcher: R times it at the range.
                range * u.scale
            } else {
                bail!(
                    "{here}: `unit` `{s}` is {}: the miss is a length at the range (m) or an \
                     angle seen from the launcher (mil, mrad)",
                    what(&u, s)
                );
            };
            (s.to_string(), k)
        }
    };
    let mut written: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for (i, row) in ROWS.iter().enumerate() {
        let v = miss.get(*row).ok_or_else(|| {
            anyhow!(
                "{}: `[miss]` has no row `{row}` (both `range` and `deflection` are needed; a \
                 row of zeros for none)",
                at(miss_v.span().start)
            )
        })?;
        written[i] = numbers(row, v, false)?;
    }
    let metres = written.clone().map(|r| {
        r.iter()
            .zip(&columns)
            .map(|(m, c)| m * to_metres * c.scale)
            .collect()
    });
    Ok(Map {
        file: file.to_string(),
        range,
        columns,
        nominal,
        unit,
        written,
        metres,
    })
}

/// The probability that a normal of zero mean with the principal sigmas
/// `s1 >= s2 > 0` falls within `c` of its centre:
///
/// ```text
/// P(c) = 1/(2 pi s1 s2) int_0^{2 pi} (1 - exp(-c^2 g/2)) / g  dphi,
///        g(phi) = cos^2 phi / s1^2 + sin^2 phi / s2^2
/// ```
///
/// (the density in polar coordinates integrated over the radius), by
/// adaptive Simpson over a quarter turn.
pub fn normal_within(c: f64, s1: f64, s2: f64) -> f64 {
    let (a, b) = (1.0 / (s1 * s1), 1.0 / (s2 * s2));
    let f = |phi: f64| {
        let (co, si) = (phi.cos(), phi.sin());
        let g = a * co * co + b * si * si;
        // (1 - exp(-x)) / g without cancellation for small x.
        -(-0.5 * c * c * g).exp_m1() / g
    };
    let quarter = std::f64::consts::FRAC_PI_2;
    4.0 * simpson(&f, 0.0, quarter, 1e-14 * s1 * s1) / (std::f64::consts::TAU * s1 * s2)
}

/// Adaptive Simpson's rule on `[a, b]` to an absolute tolerance `tol`.
fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    fn step(
        f: &dyn Fn(f64) -> f64,
        (a, fa): (f64, f64),
        (m, fm): (f64, f64),
        (b, fb): (f64, f64),
        whole: f64,
        tol: f64,
        depth: u32,
    ) -> f64 {
        let (l, r) = (0.5 * (a + m), 0.5 * (m + b));
        let (fl, fr) = (f(l), f(r));
        let left = (m - a) / 6.0 * (fa + 4.0 * fl + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * fr + fb);
        let delta = left + right - whole;
        if depth == 0 || delta.abs() <= 15.0 * tol {
            return left + right + delta / 15.0;
        }
        step(f, (a, fa), (l, fl), (m, fm), left, 0.5 * tol, depth - 1)
            + step(f, (m, fm), (r, fr), (b, fb), right, 0.5 * tol, depth - 1)
    }
    // A first split into 16 panels, so that no narrow peak goes unseen.
    let panels = 16;
    let h = (b - a) / panels as f64;
    (0..panels)
        .map(|k| {
            let (x0, x1) = (a + h * k as f64, a + h * (k + 1) as f64);
            let xm = 0.5 * (x0 + x1);
            let (f0, fm, f1) = (f(x0), f(xm), f(x1));
            let whole = h / 6.0 * (f0 + 4.0 * fm + f1);
            step(
                f,
                (x0, f0),
                (xm, fm),
                (x1, f1),
                whole,
                tol / panels as f64,
                40,
            )
        })
        .sum()
}

/// The median of `|N(0, 1)|`: the CEP of a normal spread along one axis,
/// in its sigma.
pub const HALF_NORMAL_MEDIAN: f64 = 0.674_489_750_196_081_7;

/// The CEP of a normal of zero mean with the principal sigmas
/// `s1 >= s2 >= 0`: the `c` with `P(c) = 1/2` ([`normal_within`]), by bisection
/// between the degenerate (`0.67449 s1`) and the circular (`1.1774 s1`)
/// cases, which bound it.
pub fn normal_cep(s1: f64, s2: f64) -> f64 {
    let (s1, s2) = if s1 >= s2 { (s1, s2) } else { (s2, s1) };
    if !(s1.is_finite() && s2.is_finite()) || s1 <= 0.0 {
        return if s1 == 0.0 { 0.0 } else { f64::NAN };
    }
    if s2 <= 1e-9 * s1 {
        return HALF_NORMAL_MEDIAN * s1;
    }
    let (mut lo, mut hi) = (
        0.999 * HALF_NORMAL_MEDIAN * s1,
        1.001 * (2.0 * std::f64::consts::LN_2).sqrt() * s1,
    );
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if normal_within(mid, s1, s2) < 0.5 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * s1 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The misses of a dispersion and what they tell.
#[derive(Debug, Clone)]
pub struct Misses {
    /// Each launch's miss `(range, deflection)` in metres (NaN where a
    /// quantity the map reads is NaN).
    pub points: Vec<(f64, f64)>,
    /// Launches with a finite miss.
    pub n: usize,
    /// The mean point of impact relative to the aim point \[m\].
    pub bias: (f64, f64),
    /// The covariance about it (`n - 1`): `s_rr`, `s_dd`, `s_rd` \[m^2\].
    pub cov: (f64, f64, f64),
    /// The sigmas along the principal axes, larger first \[m\].
    pub axes: (f64, f64),
    /// The angle of the larger axis from the range axis towards the
    /// deflection axis \[rad\].
    pub angle: f64,
    /// Shares of the launches inside the 1 and the 2 sigma ellipse.
    pub inside: [f64; 2],
    /// The median distance of the impacts from the mean point \[m\].
    pub cep_empirical: f64,
    /// The CEP of the normal with the fitted covariance \[m\].
    pub cep_normal: f64,
}

impl Misses {
    /// The statistics of the misses `points` (see the module docs).
    pub fn of_points(points: Vec<(f64, f64)>) -> Self {
        let finite: Vec<(f64, f64)> = (points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .copied()
            .collect();
        let n = finite.len();
        let nf = n as f64;
        let nan = f64::NAN;
        let (mx, my) = if n == 0 {
            (nan, nan)
        } else {
            (
                finite.iter().map(|p| p.0).sum::<f64>() / nf,
                finite.iter().map(|p| p.1).sum::<f64>() / nf,
            )
        };
        let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
        for &(a, b) in &finite {
            sxx += (a - mx) * (a - mx);
            syy += (b - my) * (b - my);
            sxy += (a - mx) * (b - my);
        }
        let cov = if n > 1 {
            let d = nf - 1.0;
            (sxx / d, syy / d, sxy / d)
        } else {
            (nan, nan, nan)
        };
        let (axes, angle) = principal(cov);
        let det = covariance_det(cov);
        let share = |k: f64| {
            if det.is_nan() || det <= 0.0 {
                return nan;
            }
            let inside = (finite.iter())
                .filter(|&&(a, b)| {
                    let (dx, dy) = (a - mx, b - my);
                    (cov.1 * dx * dx - 2.0 * cov.2 * dx * dy + cov.0 * dy * dy) / det <= k * k
                })
                .count();
            inside as f64 / nf
        };
        let distances: Vec<f64> = (finite.iter())
            .map(|&(a, b)| (a - mx).hypot(b - my))
            .collect();
        let sorted = super::stats::sorted_finite(&distances);
        Self {
            n,
            bias: (mx, my),
            cov,
            axes,
            angle,
            inside: [share(1.0), share(2.0)],
            cep_empirical: super::stats::percentile(&sorted, 50.0),
            cep_normal: normal_cep(axes.0, axes.1),
            points,
        }
    }

    /// The `k` sigma ellipse about the mean point as a closed curve of `m`
    /// points `(range, deflection)`.
    pub fn ellipse(&self, k: f64, m: usize) -> Vec<(f64, f64)> {
        let (c, s) = (self.angle.cos(), self.angle.sin());
        (0..=m)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / m as f64;
                let (u, v) = (k * self.axes.0 * t.cos(), k * self.axes.1 * t.sin());
                (self.bias.0 + c * u - s * v, self.bias.1 + s * u + c * v)
            })
            .collect()
    }

    /// The circle of radius `r` about the mean point, `m` points.
    pub fn circle(&self, r: f64, m: usize) -> Vec<(f64, f64)> {
        (0..=m)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / m as f64;
                (self.bias.0 + r * t.cos(), self.bias.1 + r * t.sin())
            })
            .collect()
    }
}

/// Points of impact kept for the figure (the first finite ones).
pub const DRAWN: usize = 5000;

/// The misses of a dispersion computed in passes over its samples on disk,
/// so that the memory does not grow with the samples: pass 1 the mean
/// point of impact, pass 2 `miss.csv` (each row needs the distance from
/// that point) and the covariance, pass 3 the shares inside the ellipses,
/// and the median distance (the empirical CEP) by the exact order
/// statistics of [`Select`](super::stream::Select) from pass 2 on, as many
/// passes as it needs. The same sums in the same order as
/// [`Misses::of_points`], so the same bits.
pub struct Streamed<'a> {
    map: &'a Map,
    csv_path: std::path::PathBuf,
    csv: Option<std::io::BufWriter<std::fs::File>>,
    line: String,
    sample: usize,
    n: usize,
    sums: (f64, f64),
    squares: (f64, f64, f64),
    inside: [usize; 2],
    order: Option<super::stream::Select>,
    m: Misses,
}

impl<'a> Streamed<'a> {
    /// The misses under `map`, `miss.csv` written to `csv_path`.
    pub fn new(map: &'a Map, csv_path: std::path::PathBuf) -> Self {
        let nan = f64::NAN;
        Self {
            map,
            csv_path,
            csv: None,
            line: String::new(),
            sample: 0,
            n: 0,
            sums: (-0.0, -0.0),
            squares: (0.0, 0.0, 0.0),
            inside: [0, 0],
            order: None,
            m: Misses {
                points: Vec::new(),
                n: 0,
                bias: (nan, nan),
                cov: (nan, nan, nan),
                axes: (nan, nan),
                angle: nan,
                inside: [nan, nan],
                cep_empirical: nan,
                cep_normal: nan,
            },
        }
    }

    /// Whether pass `pass` (from 1) is needed.
    pub fn needs(&self, pass: usize) -> bool {
        pass <= 3 || self.order.as_ref().is_some_and(|o| o.pending())
    }

    /// Before pass `pass`.
    pub fn begin(&mut self, pass: usize) -> Result<()> {
        self.sample = 0;
        if pass == 2 {
            let file = std::fs::File::create(&self.csv_path)
                .map_err(|e| anyhow!("cannot write `{}`: {e}", self.csv_path.display()))?;
            let mut w = std::io::BufWriter::new(file);
            self.write(&mut w, CSV_HEADER)?;
            self.csv = Some(w);
        }
        if let Some(o) = &mut self.order {
            o.begin();
        }
        Ok(())
    }

    fn write(&self, w: &mut impl std::io::Write, text: &str) -> Result<()> {
        w.write_all(text.as_bytes())
            .map_err(|e| anyhow!("cannot write `{}`: {e}", self.csv_path.display()))
    }

    /// One launch of pass `pass`, whose quantities are `values`.
    pub fn add(&mut self, pass: usize, values: &[f64]) -> Result<()> {
        let (a, b) = self.map.miss(values);
        let k = self.sample;
        self.sample += 1;
        let finite = a.is_finite() && b.is_finite();
        let (mx, my) = self.m.bias;
        match pass {
            1 if finite => {
                self.n += 1;
                self.sums.0 += a;
                self.sums.1 += b;
                if self.m.points.len() < DRAWN {
                    self.m.points.push((a, b));
                }
            }
            2 => {
                self.line.clear();
                csv_row(&mut self.line, self.map, k, (a, b), (mx, my));
                let mut w = self.csv.take();
                if let Some(w) = &mut w {
                    let line = std::mem::take(&mut self.line);
                    let r = self.write(w, &line);
                    self.line = line;
                    r?;
                }
                self.csv = w;
                if finite {
                    let (dx, dy) = (a - mx, b - my);
                    self.squares.0 += dx * dx;
                    self.squares.1 += dy * dy;
                    self.squares.2 += dx * dy;
                }
            }
            3 if finite => {
                let (cov, det) = (self.m.cov, covariance_det(self.m.cov));
                let (dx, dy) = (a - mx, b - my);
                let r2 = (cov.1 * dx * dx - 2.0 * cov.2 * dx * dy + cov.0 * dy * dy) / det;
                for (i, k) in [1.0f64, 2.0].iter().enumerate() {
                    self.inside[i] += usize::from(r2 <= k * k);
                }
            }
            _ => {}
        }
        if pass >= 2 && finite {
            if let Some(o) = &mut self.order {
                o.add((a - mx).hypot(b - my));
            }
        }
        Ok(())
    }

    /// After pass `pass`.
    pub fn end(&mut self, pass: usize) -> Result<()> {
        if let Some(o) = &mut self.order {
            o.end();
        }
        let (n, nf) = (self.n, self.n as f64);
        match pass {
            1 => {
                self.m.n = n;
                if n > 0 {
                    self.m.bias = (self.sums.0 / nf, self.sums.1 / nf);
                }
                let ranks = median_ranks(n);
                self.order = Some(super::stream::Select::new(n as u64, &ranks));
            }
            2 => {
                if let Some(mut w) = self.csv.take() {
                    std::io::Write::flush(&mut w)
                        .map_err(|e| anyhow!("cannot write `{}`: {e}", self.csv_path.display()))?;
                }
                if n > 1 {
                    let d = nf - 1.0;
                    let s = self.squares;
                    self.m.cov = (s.0 / d, s.1 / d, s.2 / d);
                }
                let (axes, angle) = principal(self.m.cov);
                self.m.axes = axes;
                self.m.angle = angle;
                self.m.cep_normal = normal_cep(axes.0, axes.1);
            }
            3 => {
                let det = covariance_det(self.m.cov);
                if !(det.is_nan() || det <= 0.0) {
                    self.m.inside = self.inside.map(|c| c as f64 / nf);
                }
            }
            _ => {}
        }
        Ok(())
    }

    /// The statistics, once no pass is needed (the points: the first
    /// [`DRAWN`] finite ones).
    pub fn finish(mut self) -> Misses {
        if let Some(o) = &self.order {
            self.m.cep_empirical = super::stats::percentile_by(self.n, 50.0, |i| o.get(i as u64));
        }
        self.m
    }
}

/// The ranks the median of `n` values interpolates between.
fn median_ranks(n: usize) -> Vec<u64> {
    if n == 0 {
        return Vec::new();
    }
    let r = 0.5 * (n - 1) as f64;
    let lo = r.floor() as u64;
    vec![lo, (lo + 1).min(n as u64 - 1)]
}

/// The determinant of the covariance `(s_rr, s_dd, s_rd)`.
fn covariance_det(cov: (f64, f64, f64)) -> f64 {
    cov.0 * cov.1 - cov.2 * cov.2
}

/// The sigmas along the principal axes (larger first) and the larger
/// one's angle from the range axis.
fn principal(cov: (f64, f64, f64)) -> ((f64, f64), f64) {
    let half = 0.5 * (cov.0 + cov.1);
    let root = (0.25 * (cov.0 - cov.1).powi(2) + cov.2 * cov.2).sqrt();
    let axes = ((half + root).sqrt(), (half - root).max(0.0).sqrt());
    let angle = 0.5 * (2.0 * cov.2).atan2(cov.0 - cov.1);
    (axes, angle)
}

/// The header of `miss.csv`.
const CSV_HEADER: &str = "sample,range [m],deflection [m],range [mil],deflection [mil],\
                          distance from the mean point of impact [m]\n";

/// One row of `miss.csv`: launch `k`'s miss `(a, b)`, `mean` the mean
/// point of impact.
fn csv_row(s: &mut String, map: &Map, k: usize, (a, b): (f64, f64), mean: (f64, f64)) {
    let _ = writeln!(
        s,
        "{k},{},{},{},{},{}",
        cell(a),
        cell(b),
        cell(mils(a, map.range)),
        cell(mils(b, map.range)),
        cell((a - mean.0).hypot(b - mean.1))
    );
}

/// Mils of `metres` at the range `range`: the angle it subtends from the
/// launcher.
pub fn mils(metres: f64, range: f64) -> f64 {
    metres / range / MIL
}

/// `miss.csv`: every launch's miss in metres and mils and its distance
/// from the mean point of impact (of misses in memory; a dispersion writes
/// it through [`Streamed`]).
pub fn csv(map: &Map, m: &Misses) -> String {
    let mut s = String::from(CSV_HEADER);
    for (k, &p) in m.points.iter().enumerate() {
        csv_row(&mut s, map, k, p, m.bias);
    }
    s
}

/// `miss.json`: the map as read and the statistics of the misses.
pub fn json(map: &Map, m: &Misses, quantities: &[Quantity]) -> String {
    let r = map.range;
    let both = |v: f64| serde_json::json!({ "m": finite(v), "mil": finite(mils(v, r)) });
    let columns: Vec<serde_json::Value> = (map.columns.iter())
        .zip(&map.nominal)
        .enumerate()
        .map(|(j, (c, x0))| {
            let q = &quantities[c.quantity];
            serde_json::json!({
                "quantity": c.key,
                "unit": q.unit,
                "nominal": x0,
                "range_m_per_unit": map.metres[0][j],
                "deflection_m_per_unit": map.metres[1][j],
                "written_unit": c.unit,
                "written": [map.written[0][j], map.written[1][j]],
            })
        })
        .collect();
    let doc = serde_json::json!({
        "map": {
            "file": map.file,
            "range_m": r,
            "unit": map.unit,
            "columns": columns,
        },
        "mil": "NATO mil, 6400 to the turn; a miss in mils is the angle it subtends from the launcher, metres / range",
        "launches": m.n,
        "bias": {
            "what": "the mean point of impact relative to the aim point",
            "range": both(m.bias.0),
            "deflection": both(m.bias.1),
            "distance": both(m.bias.0.hypot(m.bias.1)),
        },
        "random": {
            "what": "the spread about the mean point of impact: sample covariance (n - 1)",
            "sigma_range": both(m.cov.0.sqrt()),
            "sigma_deflection": both(m.cov.1.sqrt()),
            "correlation": finite(m.cov.2 / (m.cov.0 * m.cov.1).sqrt()),
            "covariance_m2": [[finite(m.cov.0), finite(m.cov.2)], [finite(m.cov.2), finite(m.cov.1)]],
            "principal_sigma_1": both(m.axes.0),
            "principal_sigma_2": both(m.axes.1),
            "principal_axis_1_from_range_axis_deg": finite(m.angle.to_degrees()),
            "inside_1_sigma_ellipse": finite(m.inside[0]),
            "inside_2_sigma_ellipse": finite(m.inside[1]),
        },
        "cep": {
            "what": "the radius of the circle about the mean point of impact that holds half of the impacts",
            "empirical": both(m.cep_empirical),
            "empirical_how": "the median of the launches' distances from the mean point of impact",
            "normal": both(m.cep_normal),
            "normal_how": "exact for the normal with the fitted covariance: P(R <= CEP) = 1/2, integrated numerically",
            "approximation_0_5887": both(0.5887 * (m.axes.0 + m.axes.1)),
            "approximation_how": "0.5887 (sigma_1 + sigma_2), the usual approximation (within a few per cent for sigma_2 / sigma_1 above 0.3)",
        },
    });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text
}

/// A number for JSON: `null` where not finite.
fn finite(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// The lines of the summary text.
pub fn text(map: &Map, m: &Misses) -> String {
    let r = map.range;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\nmiss at {} m by the map of `{}` ({} launches; a mil is 1/6400 turn, the angle seen \
         from the launcher):",
        super::plot::short(r),
        map.file,
        m.n
    );
    let _ = writeln!(
        s,
        "{:<48} {:>11} {:>11} {:>9} {:>9}",
        "", "range [m]", "defl. [m]", "[mil]", "[mil]"
    );
    let mut line = |what: &str, a: f64, b: f64| {
        let _ = writeln!(
            s,
            "{what:<48} {:>11} {:>11} {:>9} {:>9}",
            num(a),
            num(b),
            num(mils(a, r)),
            num(mils(b, r))
        );
    };
    line("bias: mean point of impact - aim point", m.bias.0, m.bias.1);
    line(
        "random: sigma about the mean point",
        m.cov.0.sqrt(),
        m.cov.1.sqrt(),
    );
    let _ = writeln!(
        s,
        "principal sigmas {} m and {} m ({} and {} mil), the larger at {:.1} deg from the range \
         axis",
        num(m.axes.0),
        num(m.axes.1),
        num(mils(m.axes.0, r)),
        num(mils(m.axes.1, r)),
        m.angle.to_degrees()
    );
    let _ = writeln!(
        s,
        "CEP about the mean point: {} m ({} mil), the median distance of the impacts; {} m ({} \
         mil) for the normal of the fitted covariance (exact)",
        num(m.cep_empirical),
        num(mils(m.cep_empirical, r)),
        num(m.cep_normal),
        num(mils(m.cep_normal, r))
    );
    s
}

/// Writes `miss.json` and (with `plots`) `miss.svg` of the misses `m`
/// into `staging`, whose `miss.csv` [`Streamed`] wrote; returns the files
/// written and the lines of the summary text.
pub fn stage(
    staging: &mut crate::cli::outdir::Staging,
    map: &Map,
    quantities: &[Quantity],
    m: &Misses,
    plots: bool,
    title: &str,
) -> Result<(Vec<String>, String)> {
    super::write(&staging.path("miss.json"), &json(map, m, quantities))?;
    let mut files = vec!["miss.csv".to_string(), "miss.json".to_string()];
    if plots {
        draw(&staging.path("miss.svg"), map, m, title)?;
        files.push("miss.svg".into());
    }
    Ok((files, text(map, m)))
}

/// The points of impact (the first 5,000 launches; the statistics of
/// all), deflection across and range up, with the 1 and 2 sigma ellipses,
/// the CEP circle about the mean point, the aim point and the mean point.
fn draw(path: &Path, map: &Map, m: &Misses, title: &str) -> Result<()> {
    use plotters::style::RGBColor;
    let r = map.range;
    let flip = |v: Vec<(f64, f64)>| v.into_iter().map(|(a, b)| (b, a)).collect::<Vec<_>>();
    let points = flip(
        (m.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .take(DRAWN)
            .copied()
            .collect(),
    );
    let (red, orange, green) = (
        RGBColor(200, 60, 40),
        RGBColor(230, 140, 20),
        RGBColor(20, 150, 60),
    );
    let mut curves = Vec::new();
    if m.axes.0.is_finite() {
        curves.push((red, flip(m.ellipse(1.0, 200))));
        curves.push((orange, flip(m.ellipse(2.0, 200))));
    }
    if m.cep_empirical.is_finite() {
        curves.push((green, flip(m.circle(m.cep_empirical, 200))));
    }
    let pct = |x: f64| {
        if x.is_finite() {
            format!("{:.1} %", 100.0 * x)
        } else {
            "-".to_string()
        }
    };
    let note = [
        format!(
            "red: 1 σ ellipse, {} of the launches inside (a normal: 39.3 %)",
            pct(m.inside[0])
        ),
        format!(
            "orange: 2 σ ellipse, {} inside (a normal: 86.5 %)",
            pct(m.inside[1])
        ),
        format!(
            "green: the CEP circle about the mean point, {} m = {} mil (the median distance)",
            num(m.cep_empirical),
            num(mils(m.cep_empirical, r))
        ),
        format!(
            "the CEP of the normal of the fitted covariance: {} m",
            num(m.cep_normal)
        ),
        format!(
            "bias (mean point - aim point): range {} m, deflection {} m",
            num(m.bias.0),
            num(m.bias.1)
        ),
        format!(
            "random part: σ {} m and {} m along the principal axes",
            num(m.axes.0),
            num(m.axes.1)
        ),
    ]
    .join("\n");
    super::plot::impacts(
        path,
        title,
        &format!(
            "each dot one launch, its miss at {} m by the linear map of `{}` (signs as its rows); \
             both axes at one scale",
            super::plot::short(r),
            map.file
        ),
        &super::plot::Impacts {
            x_label: "deflection [m]".to_string(),
            y_label: "range [m]".to_string(),
            points,
            curves,
            marks: vec![
                ("aim point".to_string(), (0.0, 0.0), RGBColor(0, 0, 0)),
                (
                    "mean point of impact".to_string(),
                    (m.bias.1, m.bias.0),
                    RGBColor(120, 40, 160),
                ),
            ],
            note,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::study::quantity::{Measure, Series};

    fn q(key: &str, unit: &str) -> Quantity {
        Quantity {
            key: key.into(),
            label: key.into(),
            unit: unit.into(),
            measure: Measure::AtEntry(Series::Output(0)),
        }
    }

    fn quantities() -> Vec<Quantity> {
        vec![
            q("exit_rocket_pitch", "rad"),
            q("exit_rocket_yaw", "rad"),
            q("exit_rocket_pitch_rate", "rad/s"),
            q("exit_speed", "m/s"),
        ]
    }

    const MAP: &str = r#"
range = "2 km"
columns = ["exit_rocket_pitch [mrad]", "exit_rocket_yaw [mrad]", "exit_rocket_pitch_rate [mrad/s]", "exit_speed"]
nominal = [0, 0, 0, "33 m/s"]
[miss]
range = [2.0, 0, 0.5, 0.8]
deflection = [0, 2.0, 0, 0]
"#;

    #[test]
    fn the_map_applies_its_coefficients_in_the_quantities_units() {
        let m = parse(MAP, "map.toml", &quantities()).unwrap();
        assert_eq!(m.range, 2000.0);
        // 2 m per mrad is 2000 m per rad; 0.5 m per mrad/s is 500 m per
        // rad/s.
        assert_eq!(m.metres[0], [2000.0, 0.0, 500.0, 0.8]);
        assert_eq!(m.nominal, [0.0, 0.0, 0.0, 33.0]);
        // 1 mrad up, 2 mrad/s, 1 m/s fast: 2 + 1 + 0.8 m long; 0.5 mrad
        // right: 1 m right.
        let (r, d) = m.miss(&[1e-3, 0.5e-3, 2e-3, 34.0]);
        assert!(
            (r - 3.8).abs() < 1e-12 && (d - 1.0).abs() < 1e-12,
            "{r} {d}"
        );
        // In mils at the range: the same row in mil, R x angle.
        let in_mils = MAP.replace("[miss]", "[miss]\nunit = \"mil\"");
        let mm = parse(&in_mils, "map.toml", &quantities()).unwrap();
        assert!((mm.metres[1][1] - 2000.0 * 2000.0 * MIL).abs() < 1e-9);
        // One mil at 2 km is 2000 * 2 pi / 6400 m.
        assert!((mils(2000.0 * MIL, 2000.0) - 1.0).abs() < 1e-12);
        // A column without a unit is in its quantity's, whatever its text.
        let odd = [q("entry_count", "rounds per tube")];
        let text =
            "range = 100\ncolumns = [\"entry_count\"]\n[miss]\nrange = [2]\ndeflection = [0]\n";
        let m = parse(text, "map.toml", &odd).unwrap();
        assert_eq!(m.miss(&[3.0]), (6.0, 0.0));
    }

    #[test]
    fn bias_and_random_part_come_apart() {
        // Four points about (10, -2): the mean is the bias, the spread is
        // the same as that of the points about the origin.
        let around = [(1.0, 0.0), (-1.0, 0.0), (0.0, 3.0), (0.0, -3.0)];
        let shifted: Vec<(f64, f64)> = around.iter().map(|p| (p.0 + 10.0, p.1 - 2.0)).collect();
        let a = Misses::of_points(around.to_vec());
        let b = Misses::of_points(shifted);
        assert_eq!(a.bias, (0.0, 0.0));
        assert!((b.bias.0 - 10.0).abs() < 1e-14 && (b.bias.1 + 2.0).abs() < 1e-14);
        // s_rr = 2/3, s_dd = 18/3, s_rd = 0.
        for m in [&a, &b] {
            assert!((m.cov.0 - 2.0 / 3.0).abs() < 1e-14, "{:?}", m.cov);
            assert!((m.cov.1 - 6.0).abs() < 1e-13 && m.cov.2.abs() < 1e-14);
            assert!((m.axes.0 - 6f64.sqrt()).abs() < 1e-13);
            assert!((m.axes.1 - (2.0f64 / 3.0).sqrt()).abs() < 1e-13);
            // The larger axis along the deflection.
            assert!((m.angle.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
            // Distances 1, 1, 3, 3: the median is 2.
            assert!((m.cep_empirical - 2.0).abs() < 1e-13);
        }
        // A launch without its quantities is left out.
        let mut with_nan = around.to_vec();
        with_nan.push((f64::NAN, 0.0));
        assert_eq!(Misses::of_points(with_nan).n, 4);
    }

    #[test]
    fn the_cep_of_a_normal_in_closed_forms() {
        // Circular: P(c) = 1 - exp(-c^2 / 2 s^2), CEP = s sqrt(2 ln 2).
        for s in [1e-3, 1.0, 250.0] {
            let want = s * (2.0 * std::f64::consts::LN_2).sqrt();
            assert!((normal_cep(s, s) / want - 1.0).abs() < 1e-12, "{s}");
            assert!((normal_within(1.3 * s, s, s) - (1.0 - (-0.845f64).exp())).abs() < 1e-12);
        }
        assert!((normal_cep(1.0, 1.0) - 1.1774).abs() < 1e-4);
        // Degenerate: the median of |N|; nearly degenerate tends to it.
        assert_eq!(normal_cep(2.0, 0.0), 2.0 * HALF_NORMAL_MEDIAN);
        assert!((normal_cep(2.0, 2e-5) / (2.0 * HALF_NORMAL_MEDIAN) - 1.0).abs() < 1e-6);
        // In between, P(CEP) = 1/2 (checked by a second quadrature: the
        // probability over the smaller axis of |Z1| within what is left).
        let (s1, s2) = (2.0, 1.0);
        let c = normal_cep(s1, s2);
        let m = 200_000;
        let (lim, h) = (c / s2, 2.0 * (c / s2) / m as f64);
        let p: f64 = (0..m)
            .map(|i| {
                let z = -lim + h * (i as f64 + 0.5);
                let rest = (c * c - s2 * s2 * z * z).max(0.0).sqrt() / s1;
                let phi = (-0.5 * z * z).exp() / (std::f64::consts::TAU).sqrt();
                phi * (2.0 * super::super::scatter::normal_cdf(rest) - 1.0) * h
            })
            .sum();
        assert!((p - 0.5).abs() < 1e-6, "{p}");
        // The usual approximation is within 2 % of it here.
        assert!((0.5887 * (s1 + s2) / c - 1.0).abs() < 0.02, "{c}");
        // The order of the sigmas does not matter.
        assert_eq!(normal_cep(1.0, 2.0), c);
    }

    #[test]
    fn the_empirical_cep_of_a_circular_normal_is_1_1774_sigma() {
        use rand::{RngExt as _, SeedableRng};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
        let n = 200_000;
        let sigma = 3.0;
        let points: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                // Box-Muller.
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                let r = sigma * (-2.0 * (1.0 - u).ln()).sqrt();
                let t = std::f64::consts::TAU * v;
                (5.0 + r * t.cos(), -1.0 + r * t.sin())
            })
            .collect();
        let m = Misses::of_points(points);
        // The sample median of Rayleigh distances has the standard error
        // 1 / (2 f(CEP) sqrt(n)) with f(CEP) = 0.5887 / sigma: 0.849
        // sigma / sqrt(n); four of them.
        let tol = 4.0 * 0.8493 * sigma / (n as f64).sqrt();
        let want = 1.1774 * sigma;
        assert!(
            (m.cep_empirical - want).abs() < tol,
            "{} {want} {tol}",
            m.cep_empirical
        );
        assert!((m.cep_normal - want).abs() < tol, "{}", m.cep_normal);
        assert!((m.inside[0] - (1.0 - (-0.5f64).exp())).abs() < 0.005);
    }

    /// The misses in passes over the samples (bounded memory) are those of
    /// all of them in memory, bit for bit, `miss.csv` byte for byte; with
    /// launches whose miss is NaN among them, and more than the order
    /// statistics gather in one pass (so the search narrows over passes).
    #[test]
    fn the_misses_in_passes_are_those_in_memory_bit_for_bit() {
        use rand::{RngExt as _, SeedableRng};
        let map = parse(MAP, "map.toml", &quantities()).unwrap();
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
        let launches: Vec<Vec<f64>> = (0..30_000)
            .map(|k| {
                let mut v: Vec<f64> = (0..4).map(|_| rng.random::<f64>() - 0.5).collect();
                v[0] *= 2e-3;
                v[1] *= 1e-3;
                v[3] += 33.0;
                if k % 997 == 5 {
                    v[2] = f64::NAN;
                }
                v
            })
            .collect();
        let points: Vec<(f64, f64)> = launches.iter().map(|v| map.miss(v)).collect();
        let whole = Misses::of_points(points);
        let dir = std::env::temp_dir().join(format!("miss-passes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv_path = dir.join("miss.csv");
        let mut streamed = Streamed::new(&map, csv_path.clone());
        let mut pass = 1;
        while streamed.needs(pass) {
            streamed.begin(pass).unwrap();
            for v in &launches {
                streamed.add(pass, v).unwrap();
            }
            streamed.end(pass).unwrap();
            pass += 1;
        }
        assert!(pass > 4, "the median took {} passes", pass - 1);
        let m = streamed.finish();
        let bits = |m: &Misses| {
            [
                m.bias.0,
                m.bias.1,
                m.cov.0,
                m.cov.1,
                m.cov.2,
                m.axes.0,
                m.axes.1,
                m.angle,
                m.inside[0],
                m.inside[1],
                m.cep_empirical,
                m.cep_normal,
            ]
            .map(f64::to_bits)
        };
        assert_eq!((m.n, bits(&m)), (whole.n, bits(&whole)));
        let finite: Vec<(f64, f64)> = (whole.points.iter())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .take(DRAWN)
            .copied()
            .collect();
        assert_eq!(m.points, finite);
        assert_eq!(
            std::fs::read_to_string(&csv_path).unwrap(),
            csv(&map, &whole)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_empirical_cep_of_an_elliptical_normal_matches_its_exact_one() {
        use rand::{RngExt as _, SeedableRng};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(11);
        let n = 200_000;
        let (s1, s2, angle) = (4.0, 1.0, 0.3f64);
        let mut normal = || {
            let (u, v): (f64, f64) = (rng.random(), rng.random());
            (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let points: Vec<(f64, f64)> = (0..n)
            .map(|_| {
                let (a, b) = (s1 * normal(), s2 * normal());
                (
                    angle.cos() * a - angle.sin() * b,
                    angle.sin() * a + angle.cos() * b,
                )
            })
            .collect();
        let m = Misses::of_points(points);
        let exact = normal_cep(s1, s2);
        // The density of the distance at the CEP, by the difference of
        // the exact probability: the sample median's standard error.
        let h = 1e-4 * exact;
        let f = (normal_within(exact + h, s1, s2) - normal_within(exact - h, s1, s2)) / (2.0 * h);
        let tol = 4.0 / (2.0 * f * (n as f64).sqrt());
        assert!(
            (m.cep_empirical - exact).abs() < tol,
            "{} {exact} {tol}",
            m.cep_empirical
        );
        assert!((m.axes.0 / s1 - 1.0).abs() < 0.01 && (m.axes.1 / s2 - 1.0).abs() < 0.01);
        assert!((m.angle - angle).abs() < 0.01, "{}", m.angle);
    }

    #[test]
    fn bad_maps_are_refused_with_their_place() {
        let qs = quantities();
        let err = |text: &str| parse(text, "m.toml", &qs).unwrap_err().to_string();
        let e = err(&MAP.replace("exit_rocket_yaw [mrad]", "exit_rocket_yawn [mrad]"));
        assert!(
            e.starts_with("m.toml:3:40: `exit_rocket_yawn` is not a quantity"),
            "{e}"
        );
        assert!(e.contains("did you mean `exit_rocket_yaw`?"), "{e}");
        let e = err(&MAP.replace("[0, 2.0, 0, 0]", "[0, 2.0, 0]"));
        assert!(
            e.starts_with("m.toml:7:14: `deflection` has 3 numbers, but there are 4 columns"),
            "{e}"
        );
        let e = err(&MAP.replace("[0, 2.0, 0, 0]", "[0, 2.0, nan, 0]"));
        assert!(
            e.starts_with(
                "m.toml:7:23: `deflection`: the number for `exit_rocket_pitch_rate` is not finite"
            ),
            "{e}"
        );
        let e = err(&MAP.replace("range = \"2 km\"\n", ""));
        assert!(e.starts_with("m.toml:1:1: missing `range`"), "{e}");
        let e = err(&MAP.replace("\"2 km\"", "\"2 s\""));
        assert!(e.starts_with("m.toml:2:9: `range`: `2 s` is a time"), "{e}");
        let e = err(&MAP.replace("\"2 km\"", "-5"));
        assert!(
            e.contains("m.toml:2:9: `range` must be a finite length > 0"),
            "{e}"
        );
        let e = err(&MAP.replace("pitch_rate [mrad/s]", "pitch_rate [mrad]"));
        assert!(e.starts_with("m.toml:3:66: `exit_rocket_pitch_rate`: `mrad` is an angle, but the quantity is in `rad/s`"), "{e}");
        let e = err(&MAP.replace("deflection = [0, 2.0, 0, 0]\n", ""));
        assert!(e.contains("has no row `deflection`"), "{e}");
        let e = err(&MAP.replace("[miss]", "[miss]\nunit = \"s\""));
        assert!(e.contains("m.toml:6:8: `unit` `s` is a time"), "{e}");
        let e = err(&MAP.replace("[miss]", "rnage = 1\n[miss]"));
        assert!(e.starts_with("m.toml:5:9: unknown key `rnage`"), "{e}");
        let e = err(&MAP.replace("\"33 m/s\"", "\"33 kg\""));
        assert!(e.starts_with("m.toml:4:21: `nominal`:"), "{e}");
        let e = err("range = [");
        assert!(e.starts_with("m.toml:1:"), "{e}");
        let e = err(&MAP.replace("\"exit_speed\"", "\"exit_rocket_pitch\""));
        assert!(e.contains("given twice"), "{e}");
    }
}
