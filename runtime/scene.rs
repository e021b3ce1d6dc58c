//! Scene files (TOML): parsing and validation with messages that name the key and the
//! allowed values.
//!
//! ```toml
//! [beam]     length = 1.0
//! [section]  E = 2.1e11  G = 8.1e10  rho = 7850.0  A = 3.14e-4  Iy = 7.85e-9  Iz = 7.85e-9
//!            # or shape = "circle", radius = 0.01  /  shape = "rectangle", b = .., h = ..
//! [mesh]     elements = 20   basis = "hermite"      # or "bspline", degree = 3; grading, quadrature
//!            # elements = "auto", target_error = 1e-8: refine until the tip's estimated error meets it
//! [model]    theory = "enhanced"                    # naive | linear | exact | rod
//!            gravity = 9.81  rotary_inertia = true  fields = "auto"  # | "3d" | "planar"
//! [[bc]]     at = "start"  kind = "clamped"         # pinned | free, or fix = ["u", "v", "v'"], values = [..]
//! [[load]]   at = "end"  force = [0.0, 0.0, -100.0]  moment = [0.0, 0.0, 0.0]  moment_kind = "dead" # | "paper"
//! [[load]]   distributed = [0.0, 0.0, -1.0]          # per unit length; distributed_torque = 0.0
//! [analysis] kind = "static"  steps = 10  tolerance = 1e-10  max_iterations = 30
//!            tangent = "auto" | "f64" | "double-double" (static: the tangent's precision;
//!                      "auto", the default: double-double on fine meshes)
//!            # dynamic: dt, t_end, rho_inf = 0.9, initial = "rest" | "static"; modal: modes = 6, prestress = false
//!            # stability: max_load_factor = 1.0, steps = 20, tolerance = 1e-10 (divergence / flutter on the path)
//! [output]   dir = "out"
//! ```
//!
//! ```
//! let scene = enbeam::scene::Scene::parse(r#"
//! [beam]
//! length = 1.0
//! [section]
//! E = 2.1e11
//! G = 8.1e10
//! rho = 7850.0
//! shape = "circle"
//! radius = 0.01
//! [[bc]]
//! at = "start"
//! kind = "clamped"
//! [[load]]
//! at = "end"
//! force = [0.0, -10.0, 0.0]
//! "#).unwrap();
//! assert_eq!(scene.problem.variant_name().unwrap(), "enhanced_planar_static");
//! let bad = "[beam]\nlength = 1.0\n[section]\nE = 1.0\nG = 1.0\nA = 1.0\nIy = 1.0\nIz = 1.0\n[mesh]\nbasis = \"lagrange\"\n";
//! let err = enbeam::scene::Scene::parse(bad).unwrap_err();
//! assert!(err.to_string().contains("mesh.basis"));
//! ```

use std::path::Path;

use toml::{Table, Value};

use crate::basis::BasisKind;
use crate::error::{invalid, Error, Result};
use crate::problem::{
    Analysis, Constraint, End, Field, FieldsChoice, Initial, MomentKind, PointLoad, Problem,
    Section, TangentPrecision, Theory,
};

/// A parsed scene: the problem and the output settings.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The problem.
    pub problem: Problem,
    /// `[output] dir`, if given.
    pub output_dir: Option<String>,
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "a string",
        Value::Integer(_) => "an integer",
        Value::Float(_) => "a number",
        Value::Boolean(_) => "a boolean",
        Value::Datetime(_) => "a date",
        Value::Array(_) => "an array",
        Value::Table(_) => "a table",
    }
}

struct T<'a> {
    t: &'a Table,
    path: String,
}

impl<'a> T<'a> {
    fn key(&self, k: &str) -> String {
        if self.path.is_empty() {
            k.to_string()
        } else {
            format!("{}.{k}", self.path)
        }
    }
    fn allow(&self, keys: &[&str]) -> Result<()> {
        for k in self.t.keys() {
            if !keys.contains(&k.as_str()) {
                return Err(invalid(format!(
                    "unknown key `{}`; allowed keys here: {}",
                    self.key(k),
                    keys.join(", ")
                )));
            }
        }
        Ok(())
    }
    fn num(v: &Value, key: &str) -> Result<f64> {
        let x = match v {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            other => {
                return Err(invalid(format!(
                    "`{key}` must be a number, found {}",
                    type_name(other)
                )))
            }
        };
        if !x.is_finite() {
            return Err(invalid(format!(
                "`{key}` must be a finite number, found {x}"
            )));
        }
        Ok(x)
    }
    fn f64_opt(&self, k: &str) -> Result<Option<f64>> {
        self.t
            .get(k)
            .map(|v| Self::num(v, &self.key(k)))
            .transpose()
    }
    fn f64_req(&self, k: &str) -> Result<f64> {
        self.f64_opt(k)?
            .ok_or_else(|| invalid(format!("missing key `{}` (a number)", self.key(k))))
    }
    fn f64_or(&self, k: &str, d: f64) -> Result<f64> {
        Ok(self.f64_opt(k)?.unwrap_or(d))
    }
    fn usize_or(&self, k: &str, d: usize) -> Result<usize> {
        match self.t.get(k) {
            None => Ok(d),
            Some(Value::Integer(i)) if *i >= 0 => Ok(*i as usize),
            Some(Value::Integer(i)) => Err(invalid(format!(
                "`{}` must be a non-negative integer, found {i}",
                self.key(k)
            ))),
            Some(other) => Err(invalid(format!(
                "`{}` must be an integer, found {}",
                self.key(k),
                type_name(other)
            ))),
        }
    }
    fn bool_or(&self, k: &str, d: bool) -> Result<bool> {
        match self.t.get(k) {
            None => Ok(d),
            Some(Value::Boolean(b)) => Ok(*b),
            Some(other) => Err(invalid(format!(
                "`{}` must be true or false, found {}",
                self.key(k),
                type_name(other)
            ))),
        }
    }
    fn str_opt(&self, k: &str) -> Result<Option<&'a str>> {
        match self.t.get(k) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.as_str())),
            Some(other) => Err(invalid(format!(
                "`{}` must be a string, found {}",
                self.key(k),
                type_name(other)
            ))),
        }
    }
    fn choice(&self, k: &str, allowed: &[&str], d: &'a str) -> Result<&'a str> {
        let s = self.str_opt(k)?.unwrap_or(d);
        if allowed.contains(&s) {
            Ok(s)
        } else {
            Err(invalid(format!(
                "`{}` = \"{s}\" is not allowed; allowed values: {}",
                self.key(k),
                allowed
                    .iter()
                    .map(|a| format!("\"{a}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            )))
        }
    }
    fn vec3(&self, k: &str) -> Result<Option<[f64; 3]>> {
        match self.t.get(k) {
            None => Ok(None),
            Some(Value::Array(a)) if a.len() == 3 => {
                let mut out = [0.0; 3];
                for (i, v) in a.iter().enumerate() {
                    out[i] = Self::num(v, &format!("{}[{i}]", self.key(k)))?;
                }
                Ok(Some(out))
            }
            Some(Value::Array(a)) => Err(invalid(format!(
                "`{}` must be an array of 3 numbers, found {} elements",
                self.key(k),
                a.len()
            ))),
            Some(other) => Err(invalid(format!(
                "`{}` must be an array of 3 numbers, found {}",
                self.key(k),
                type_name(other)
            ))),
        }
    }
    fn sub(&self, k: &str) -> Result<Option<T<'a>>> {
        match self.t.get(k) {
            None => Ok(None),
            Some(Value::Table(t)) => Ok(Some(T {
                t,
                path: self.key(k),
            })),
            Some(other) => Err(invalid(format!(
                "`{}` must be a table ([{k}]), found {}",
                self.key(k),
                type_name(other)
            ))),
        }
    }
    fn array_of_tables(&self, k: &str) -> Result<Vec<T<'a>>> {
        match self.t.get(k) {
            None => Ok(vec![]),
            Some(Value::Array(a)) => a
                .iter()
                .enumerate()
                .map(|(i, v)| match v {
                    Value::Table(t) => Ok(T {
                        t,
                        path: format!("{k}[{i}]"),
                    }),
                    other => Err(invalid(format!(
                        "`{k}[{i}]` must be a table ([[{k}]]), found {}",
                        type_name(other)
                    ))),
                })
                .collect(),
            Some(Value::Table(t)) => Ok(vec![T {
                t,
                path: k.to_string(),
            }]),
            Some(other) => Err(invalid(format!(
                "`{k}` must be an array of tables ([[{k}]]), found {}",
                type_name(other)
            ))),
        }
    }
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Integer(i) => i.to_string(),
        Value::Float(x) => x.to_string(),
        Value::Boolean(b) => b.to_string(),
        other => type_name(other).to_string(),
    }
}

impl Scene {
    /// Reads and parses a scene file.
    pub fn from_file(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.display().to_string(),
            cause,
        })?;
        Scene::parse(&text).map_err(|e| match e {
            Error::Invalid(m) => Error::Invalid(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// Parses and validates a scene.
    pub fn parse(text: &str) -> Result<Scene> {
        let root: Table = toml::from_str(text).map_err(|e| invalid(format!("TOML syntax: {e}")))?;
        let r = T {
            t: &root,
            path: String::new(),
        };
        let empty_table = Table::new();
        let e_t: &Table = &empty_table;
        r.allow(&[
            "beam", "section", "mesh", "model", "bc", "load", "analysis", "output",
        ])?;
        let beam = r
            .sub("beam")?
            .ok_or_else(|| invalid("missing table [beam] (with `beam.length`)"))?;
        beam.allow(&["length"])?;
        let length = beam.f64_req("length")?;

        let sec = r
            .sub("section")?
            .ok_or_else(|| invalid("missing table [section] (with `section.E`, `section.G` and `section.A`, `section.Iy`, `section.Iz` or `section.shape`)"))?;
        sec.allow(&[
            "E", "G", "rho", "A", "Iy", "Iz", "J", "shape", "radius", "b", "h",
        ])?;
        let e = sec.f64_req("E")?;
        let g = sec.f64_req("G")?;
        let rho = sec.f64_or("rho", 0.0)?;
        let shape = sec.choice("shape", &["none", "circle", "rectangle"], "none")?;
        // A shape and explicit constants together would silently drop one of them.
        let (own, foreign): (&[&str], &[&str]) = match shape {
            "circle" => (&["radius"], &["A", "Iy", "Iz", "b", "h"]),
            "rectangle" => (&["b", "h"], &["A", "Iy", "Iz", "radius"]),
            _ => (&["A", "Iy", "Iz"], &["radius", "b", "h"]),
        };
        if let Some(k) = foreign.iter().find(|k| sec.t.contains_key(**k)) {
            let k = sec.key(k);
            return Err(invalid(if shape == "none" {
                format!("`{k}` needs `section.shape` (\"circle\" takes `radius`, \"rectangle\" takes `b`, `h`): give either shape + radius (or b, h), or A, Iy, Iz")
            } else {
                format!(
                    "`section.shape` = \"{shape}\" and `{k}` are both given: give either shape + {}, or A, Iy, Iz",
                    own.join(", ")
                )
            }));
        }
        // The dimensions of a shape: positive, and such that A, Iy, Iz (up to the 4th power)
        // are in the range `Problem::validate` accepts, [1e-100, 1e100].
        let dim = |k: &str| -> Result<f64> {
            let x = sec.f64_req(k)?;
            if x > 0.0 {
                Ok(x)
            } else {
                Err(invalid(format!(
                    "`{}` must be a positive number, got {x}",
                    sec.key(k)
                )))
            }
        };
        let derived = |s: Section, keys: &str| -> Result<Section> {
            if [s.a, s.iy, s.iz]
                .iter()
                .all(|x| (1e-100..=1e100).contains(x))
            {
                Ok(s)
            } else {
                Err(invalid(format!(
                    "{keys} give A = {:e}, Iy = {:e}, Iz = {:e}: each must be in [1e-100, 1e100] (rescale the units)",
                    s.a, s.iy, s.iz
                )))
            }
        };
        let section = match shape {
            "circle" => derived(
                Section::circle(e, g, rho, dim("radius")?),
                "`section.radius`",
            )?,
            "rectangle" => derived(
                Section::rectangle(e, g, rho, dim("b")?, dim("h")?),
                "`section.b` and `section.h`",
            )?,
            _ => Section {
                e,
                g,
                rho,
                a: sec.f64_req("A")?,
                iy: sec.f64_req("Iy")?,
                iz: sec.f64_req("Iz")?,
                j: None,
            },
        };
        // `J`: the St-Venant torsion constant (default the polar moment Iy + Iz), with any
        // way of giving the section.
        let section = match sec.t.get("J") {
            Some(_) => section.with_torsion_constant(sec.f64_req("J")?),
            None => section,
        };
        let mut p = Problem::new(length, section);

        let empty = T {
            t: e_t,
            path: "mesh".into(),
        };
        let mesh = r.sub("mesh")?.unwrap_or(empty);
        mesh.allow(&[
            "elements",
            "basis",
            "degree",
            "grading",
            "quadrature",
            "target_error",
        ])?;
        // `elements = "auto"`: accuracy on request (`target_error`, default 1e-8).
        match mesh.t.get("elements") {
            Some(Value::String(a)) if a == "auto" => {
                p = p.elements_auto(
                    mesh.f64_or("target_error", crate::solve::refine::DEFAULT_TARGET)?,
                );
            }
            Some(v @ Value::String(_)) => {
                return Err(invalid(format!(
                    "`mesh.elements` = {} is not allowed; allowed values: a positive integer or \"auto\"",
                    show(v)
                )))
            }
            _ => {
                p.elements = mesh.usize_or("elements", 20)?;
                if mesh.t.contains_key("target_error") {
                    return Err(invalid(
                        "`mesh.target_error` needs `mesh.elements = \"auto\"` (with an integer `elements` the mesh is fixed)",
                    ));
                }
            }
        }
        p.basis = match mesh.choice("basis", &["hermite", "bspline"], "hermite")? {
            "bspline" => BasisKind::BSpline {
                degree: mesh.usize_or("degree", 3)?,
            },
            _ => {
                if mesh.t.contains_key("degree") && mesh.usize_or("degree", 3)? != 3 {
                    return Err(invalid("`mesh.degree` must be 3 for basis = \"hermite\" (use basis = \"bspline\" for other degrees)"));
                }
                BasisKind::Hermite
            }
        };
        p.grading = mesh.f64_or("grading", 1.0)?;
        if mesh.t.contains_key("quadrature") {
            p.quadrature = Some(mesh.usize_or("quadrature", 4)?);
        }

        let empty = T {
            t: e_t,
            path: "model".into(),
        };
        let model = r.sub("model")?.unwrap_or(empty);
        model.allow(&["theory", "gravity", "rotary_inertia", "fields"])?;
        p.theory = Theory::parse(model.choice(
            "theory",
            &["enhanced", "naive", "linear", "exact", "rod"],
            "enhanced",
        )?)
        .expect("validated");
        p.gravity = model.f64_or("gravity", 0.0)?;
        p.rotary_inertia = model.bool_or("rotary_inertia", true)?;
        p.fields = match model.choice("fields", &["auto", "3d", "planar"], "auto")? {
            "3d" => FieldsChoice::ThreeD,
            "planar" => FieldsChoice::Planar,
            _ => FieldsChoice::Auto,
        };

        // The [[bc]] each constraint came from, and the ends declared "free": a contradiction
        // names both entries.
        let mut owner: Vec<String> = vec![];
        let mut free_ends: Vec<(End, String)> = vec![];
        for bc in r.array_of_tables("bc")? {
            bc.allow(&["at", "kind", "fix", "values"])?;
            let at = match bc.choice("at", &["start", "end"], "")? {
                "start" => End::Start,
                _ => End::End,
            };
            let fixes: Vec<(Field, bool)> = match (bc.str_opt("kind")?, bc.t.get("fix")) {
                (Some(_), Some(_)) => return Err(invalid(format!("`{}`: give either `kind` or `fix`, not both", bc.path))),
                (Some(_), None) => match bc.choice("kind", &["clamped", "pinned", "free"], "free")? {
                    "clamped" => vec![(Field::U, false), (Field::V, false), (Field::W, false), (Field::Gamma, false), (Field::V, true), (Field::W, true)],
                    "pinned" => vec![(Field::U, false), (Field::V, false), (Field::W, false), (Field::Gamma, false)],
                    _ => vec![],
                },
                (None, Some(Value::Array(a))) => {
                    let allowed = ["u", "v", "w", "gamma", "u'", "v'", "w'", "gamma'"];
                    a.iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let s = v.as_str().unwrap_or("");
                            let k = allowed.iter().position(|x| *x == s).ok_or_else(|| {
                                invalid(format!("`{}.fix[{i}]` = {} is not allowed; allowed values: {}", bc.path, show(v), allowed.map(|x| format!("\"{x}\"")).join(", ")))
                            })?;
                            Ok((Field::ALL[k % 4], k >= 4))
                        })
                        .collect::<Result<_>>()?
                }
                (None, Some(other)) => return Err(invalid(format!("`{}.fix` must be an array of strings, found {}", bc.path, type_name(other)))),
                (None, None) => return Err(invalid(format!("`{}` needs `kind` (\"clamped\", \"pinned\", \"free\") or `fix` (e.g. [\"u\", \"v'\"])", bc.path))),
            };
            let values: Vec<f64> = match bc.t.get("values") {
                None => vec![0.0; fixes.len()],
                Some(Value::Array(a)) if a.len() == fixes.len() && bc.t.contains_key("fix") => a
                    .iter()
                    .enumerate()
                    .map(|(i, v)| T::num(v, &format!("{}.values[{i}]", bc.path)))
                    .collect::<Result<_>>()?,
                Some(_) => {
                    return Err(invalid(format!(
                        "`{}.values` must be an array of numbers of the same length as `fix`",
                        bc.path
                    )))
                }
            };
            let end = if at == End::Start { "start" } else { "end" };
            let name = |field: Field, slope: bool| {
                format!("{}{}", field.name(), if slope { "'" } else { "" })
            };
            if bc.str_opt("kind")? == Some("free") {
                if let Some((c, o)) = p.constraints.iter().zip(&owner).find(|(c, _)| c.at == at) {
                    return Err(invalid(format!("`{}.kind` = \"free\" at the {end} end contradicts `{o}`, which fixes {} there; remove one of them", bc.path, name(c.field, c.slope))));
                }
                free_ends.push((at, bc.path.clone()));
            }
            for ((field, slope), value) in fixes.into_iter().zip(values) {
                if let Some((_, o)) = free_ends.iter().find(|(e, _)| *e == at) {
                    return Err(invalid(format!("`{}` fixes {} at the {end} end, which `{o}` declares \"free\"; remove one of them", bc.path, name(field, slope))));
                }
                let twice = p.constraints.iter().zip(&owner).find(|(c, _)| {
                    c.at == at && c.field == field && c.slope == slope && c.value != value
                });
                if let Some((c, o)) = twice {
                    return Err(invalid(format!("`{}` fixes {} at the {end} end to {value}, but `{o}` fixes it to {}: contradictory boundary conditions (fix it once)", bc.path, name(field, slope), c.value)));
                }
                p.constraints.push(Constraint {
                    at,
                    field,
                    slope,
                    value,
                });
                owner.push(bc.path.clone());
            }
        }

        for ld in r.array_of_tables("load")? {
            ld.allow(&[
                "at",
                "force",
                "moment",
                "moment_kind",
                "distributed",
                "distributed_torque",
            ])?;
            let dist = ld.vec3("distributed")?;
            let dt = ld.f64_opt("distributed_torque")?;
            if dist.is_some() || dt.is_some() {
                if let Some(k) = ["at", "force", "moment", "moment_kind"]
                    .into_iter()
                    .find(|k| ld.t.contains_key(*k))
                {
                    return Err(invalid(format!("`{}`: a distributed load takes no `at`, `force`, `moment` or `moment_kind` (found `{}`; use a separate [[load]])", ld.path, ld.key(k))));
                }
                let d = dist.unwrap_or([0.0; 3]);
                for i in 0..3 {
                    p.distributed[i] += d[i];
                }
                p.distributed_torque += dt.unwrap_or(0.0);
                continue;
            }
            let s = match ld.t.get("at") {
                Some(Value::String(s)) if s == "start" => 0.0,
                Some(Value::String(s)) if s == "end" => length,
                Some(v @ (Value::Float(_) | Value::Integer(_))) => T::num(v, &ld.key("at"))?,
                Some(v) => return Err(invalid(format!("`{}.at` = {} is not allowed; allowed values: \"start\", \"end\" or a number in [0, {length}]", ld.path, show(v)))),
                None => return Err(invalid(format!("`{}` needs `at` (\"start\", \"end\" or s) or `distributed`", ld.path))),
            };
            if !(0.0..=length).contains(&s) {
                return Err(invalid(format!("`{}.at` = {s} is outside the beam; allowed values: \"start\", \"end\" or a number in [0, {length}] (`beam.length`)", ld.path)));
            }
            let force = ld.vec3("force")?.unwrap_or([0.0; 3]);
            let moment = ld.vec3("moment")?.unwrap_or([0.0; 3]);
            let moment_kind = match ld.choice("moment_kind", &["dead", "paper"], "dead")? {
                "paper" => MomentKind::Paper,
                _ => MomentKind::Dead,
            };
            p.point_loads.push(PointLoad {
                s,
                force,
                moment,
                moment_kind,
            });
        }

        let empty = T {
            t: e_t,
            path: "analysis".into(),
        };
        let an = r.sub("analysis")?.unwrap_or(empty);
        let kind = an.choice(
            "kind",
            &["static", "dynamic", "modal", "stability"],
            "static",
        )?;
        p.analysis = match kind {
            "static" => {
                an.allow(&["kind", "steps", "tolerance", "max_iterations", "tangent"])?;
                p.tangent = match an.choice("tangent", &["auto", "f64", "double-double"], "auto")? {
                    "f64" => TangentPrecision::F64,
                    "double-double" => TangentPrecision::DoubleDouble,
                    _ => TangentPrecision::Auto,
                };
                Analysis::Static {
                    steps: an.usize_or("steps", 1)?,
                    tolerance: an.f64_or("tolerance", 1e-10)?,
                    max_iterations: an.usize_or("max_iterations", 30)?,
                }
            }
            "dynamic" => {
                an.allow(&["kind", "dt", "t_end", "rho_inf", "initial", "tolerance"])?;
                Analysis::Dynamic {
                    dt: an.f64_req("dt")?,
                    t_end: an.f64_req("t_end")?,
                    rho_inf: an.f64_or("rho_inf", 0.9)?,
                    initial: match an.choice("initial", &["rest", "static"], "rest")? {
                        "static" => Initial::Static,
                        _ => Initial::Rest,
                    },
                    tolerance: an.f64_or("tolerance", 1e-8)?,
                }
            }
            "stability" => {
                an.allow(&["kind", "max_load_factor", "steps", "tolerance"])?;
                Analysis::Stability {
                    max_load_factor: an.f64_or("max_load_factor", 1.0)?,
                    steps: an.usize_or("steps", 20)?,
                    tolerance: an.f64_or("tolerance", 1e-10)?,
                }
            }
            _ => {
                an.allow(&["kind", "modes", "prestress", "tolerance"])?;
                Analysis::Modal {
                    modes: an.usize_or("modes", 6)?,
                    prestress: an.bool_or("prestress", false)?,
                    tolerance: an.f64_or("tolerance", 1e-10)?,
                }
            }
        };

        let mut output_dir = None;
        if let Some(out) = r.sub("output")? {
            out.allow(&["dir"])?;
            output_dir = out.str_opt("dir")?.map(str::to_string);
        }
        p.validate()?;
        Ok(Scene {
            problem: p,
            output_dir,
        })
    }
}
