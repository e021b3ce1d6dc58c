//! The problem definition (what a scene file describes), built in Rust with [`Problem`]'s
//! builder methods, and the variant selection.

use std::sync::Arc;

use crate::basis::BasisKind;
use crate::error::{invalid, Error, Result};
use crate::kernel::{PointKernel, SectionConstants};

/// The beam theory (the ordering of variation and substitution).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Theory {
    /// The paper's enhanced theory (Eq. 13).
    Enhanced,
    /// The usual theory (Eqs. 15-17).
    Naive,
    /// Linear theory (Eq. 39).
    Linear,
    /// Exact strains, no substitution.
    Exact,
    /// The geometrically exact extensible Kirchhoff rod (exact stretch and curvatures in the
    /// same Euler-angle coordinates, nothing substituted): the reference of `enbeam compare`.
    Rod,
}

impl Theory {
    /// Lower-case name used in variant names and scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Theory::Enhanced => "enhanced",
            Theory::Naive => "naive",
            Theory::Linear => "linear",
            Theory::Exact => "exact",
            Theory::Rod => "rod",
        }
    }

    /// Every theory, in the order of reports.
    pub const ALL: [Theory; 5] = [
        Theory::Linear,
        Theory::Naive,
        Theory::Enhanced,
        Theory::Exact,
        Theory::Rod,
    ];

    /// Whether the theory assumes zero orientation (linear, naive, enhanced): it keeps the
    /// paper's moment work whatever `moment_kind` says, and its answers carry validity
    /// warnings where rotations are not small.
    pub fn zero_orientation(&self) -> bool {
        matches!(self, Theory::Linear | Theory::Naive | Theory::Enhanced)
    }

    /// Parses a theory name.
    pub fn parse(s: &str) -> Option<Theory> {
        Some(match s {
            "enhanced" => Theory::Enhanced,
            "naive" => Theory::Naive,
            "linear" => Theory::Linear,
            "exact" => Theory::Exact,
            "rod" => Theory::Rod,
            _ => return None,
        })
    }
}

/// A displacement field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Axial displacement `u`.
    U = 0,
    /// Transverse displacement `v` (along y).
    V = 1,
    /// Transverse displacement `w` (along z).
    W = 2,
    /// Twist angle `gamma`.
    Gamma = 3,
}

impl Field {
    /// All fields in dof order.
    pub const ALL: [Field; 4] = [Field::U, Field::V, Field::W, Field::Gamma];

    /// Name used in scenes: `u`, `v`, `w`, `gamma`.
    pub fn name(&self) -> &'static str {
        ["u", "v", "w", "gamma"][*self as usize]
    }
}

/// Which end of the beam.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// `s = 0`.
    Start,
    /// `s = L`.
    End,
}

/// Section and material constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Young's modulus.
    pub e: f64,
    /// Shear modulus.
    pub g: f64,
    /// Density.
    pub rho: f64,
    /// Area.
    pub a: f64,
    /// `Iy = int z^2 dA`.
    pub iy: f64,
    /// `Iz = int y^2 dA`.
    pub iz: f64,
    /// St-Venant torsion constant `J`; `None` takes the polar moment `Iy + Iz`, the paper's
    /// (exact for a circle or a tube; too stiff for any other section: a 2:1 rectangle has
    /// `J = 0.549 (Iy + Iz)`). See [`Section::torsion_constant`].
    pub j: Option<f64>,
}

impl Section {
    /// Solid circular section of the given radius.
    pub fn circle(e: f64, g: f64, rho: f64, radius: f64) -> Section {
        let a = std::f64::consts::PI * radius * radius;
        let i = std::f64::consts::PI * radius.powi(4) / 4.0;
        Section {
            e,
            g,
            rho,
            a,
            iy: i,
            iz: i,
            j: None,
        }
    }

    /// Solid rectangle, width `b` along y and height `h` along z.
    pub fn rectangle(e: f64, g: f64, rho: f64, b: f64, h: f64) -> Section {
        Section {
            e,
            g,
            rho,
            a: b * h,
            iy: b * h.powi(3) / 12.0,
            iz: h * b.powi(3) / 12.0,
            j: None,
        }
    }

    /// The torsion constant the kernels see: `J` if given, else `Iy + Iz`.
    pub fn torsion_constant(&self) -> f64 {
        self.j.unwrap_or(self.iy + self.iz)
    }

    /// Sets the St-Venant torsion constant `J` (builder style).
    pub fn with_torsion_constant(mut self, j: f64) -> Section {
        self.j = Some(j);
        self
    }

    /// The kernel's constants. The kinematics keep every section rigid (no warping), so the
    /// shear-strain energy `2 G int (eps_xy^2 + eps_xz^2) dA` integrates to the polar moment
    /// `Iy + Iz` in torsion. With a torsion constant `J`, that whole shear-strain energy is
    /// scaled by `J / (Iy + Iz)`: the kernels get `G J / (Iy + Iz)` as their `G` (every `G`
    /// in the kernels comes from that energy; `G` appears nowhere else). Without `J` the
    /// factor is exactly 1 and `G` passes unchanged.
    pub fn constants(&self) -> SectionConstants {
        let g = match self.j {
            Some(j) => self.g * (j / (self.iy + self.iz)),
            None => self.g,
        };
        SectionConstants {
            e: self.e,
            g,
            a: self.a,
            iy: self.iy,
            iz: self.iz,
            rho: self.rho,
        }
    }
}

/// A prescribed value of a field (`slope = false`) or of its slope `d/ds` at one end.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constraint {
    /// Where.
    pub at: End,
    /// Which field.
    pub field: Field,
    /// Value (false) or slope (true).
    pub slope: bool,
    /// Prescribed value (applied with the load factor in statics).
    pub value: f64,
}

/// How a point moment does work under finite rotations (scene key `moment_kind`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MomentKind {
    /// A moment about axes fixed in space: virtual work `M . delta theta` with
    /// `skew(delta theta) = delta(R^T) R`, a configuration-dependent load with its own
    /// (unsymmetric) load stiffness (derived and emitted in `generated/loads.rs`).
    #[default]
    Dead,
    /// The paper's work `Mx delta gamma - My delta w' + Mz delta v'`: work on the Euler-angle
    /// chart's coordinates (equal to the dead moment's at zero orientation and `u' = 0`).
    Paper,
}

impl MomentKind {
    /// `"dead"` or `"paper"`.
    pub fn name(&self) -> &'static str {
        match self {
            MomentKind::Dead => "dead",
            MomentKind::Paper => "paper",
        }
    }
}

/// A point force (dead: fixed direction) and moment at arc length `s`.
///
/// The zero-orientation theories (linear, naive, enhanced) apply the moment as the paper's
/// virtual work `Mx dgamma - My dw' + Mz dv'` whatever `moment_kind` says (rotations at
/// zero orientation are their own assumption); `rod` and `exact` honour `moment_kind`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLoad {
    /// Arc length.
    pub s: f64,
    /// Force `[Fx, Fy, Fz]`.
    pub force: [f64; 3],
    /// Moment `[Mx, My, Mz]`.
    pub moment: [f64; 3],
    /// How the moment does work under finite rotations.
    pub moment_kind: MomentKind,
}

/// A user-supplied distributed load `s -> [f_u, f_v, f_w, m_gamma]` per unit length.
pub type LoadFn = Arc<dyn Fn(f64) -> [f64; 4] + Send + Sync>;

/// Which set of fields to solve for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldsChoice {
    /// Planar when nothing excites `w` or `gamma` (modal and stability analyses default to 3D).
    Auto,
    /// All four fields.
    ThreeD,
    /// `u, v` only.
    Planar,
}

/// Initial state of a dynamic analysis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// At rest, undeformed; the loads act from `t = 0` (step load).
    Rest,
    /// Static equilibrium under the loads, which are removed at `t = 0` (free vibration).
    Static,
}

/// The analysis to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Analysis {
    /// Static equilibrium with load stepping.
    Static {
        /// Initial number of load steps (adapted).
        steps: usize,
        /// Relative residual tolerance `|R| / |F|`.
        tolerance: f64,
        /// Newton iterations per step before the step is cut.
        max_iterations: usize,
    },
    /// Generalized-alpha time integration.
    Dynamic {
        /// Time step.
        dt: f64,
        /// End time.
        t_end: f64,
        /// Spectral radius at infinite frequency, in `[0, 1]`.
        rho_inf: f64,
        /// Initial condition.
        initial: Initial,
        /// Relative residual tolerance.
        tolerance: f64,
    },
    /// Frequencies and modes, linearised at the undeformed state or at the static
    /// equilibrium under the loads (`prestress = true`).
    Modal {
        /// Number of modes.
        modes: usize,
        /// Linearise about the loaded static state.
        prestress: bool,
        /// Relative residual tolerance of the prestress solve.
        tolerance: f64,
    },
    /// Stability of the static path: follow it from load factor 0 to `max_load_factor` and
    /// find the first divergence (a real eigenvalue of the tangent crosses zero) or flutter
    /// (`K x = omega^2 M x` gets a complex pair) by bisection (see [`crate::solve::stability`]).
    Stability {
        /// The largest load factor examined (the loads of the problem times this).
        max_load_factor: f64,
        /// Load increments from 0 to `max_load_factor` (cut on failure).
        steps: usize,
        /// Relative residual tolerance of the static solves.
        tolerance: f64,
    },
}

impl Analysis {
    /// Default static analysis.
    pub fn statics() -> Analysis {
        Analysis::Static {
            steps: 1,
            tolerance: 1e-10,
            max_iterations: 30,
        }
    }

    /// Default modal analysis with `modes` modes.
    pub fn modal(modes: usize) -> Analysis {
        Analysis::Modal {
            modes,
            prestress: false,
            tolerance: 1e-10,
        }
    }

    /// Default stability analysis up to `max_load_factor` in `steps` increments.
    pub fn stability(max_load_factor: f64, steps: usize) -> Analysis {
        Analysis::Stability {
            max_load_factor,
            steps,
            tolerance: 1e-10,
        }
    }

    /// Name: `static`, `dynamic`, `modal` or `stability`.
    pub fn name(&self) -> &'static str {
        match self {
            Analysis::Static { .. } => "static",
            Analysis::Dynamic { .. } => "dynamic",
            Analysis::Modal { .. } => "modal",
            Analysis::Stability { .. } => "stability",
        }
    }
}

/// A complete beam problem. Build with [`Problem::new`] and the builder methods.
///
/// ```
/// use enbeam::{Problem, Section, End, Theory, Analysis};
/// let sec = Section::circle(2.1e11, 8.1e10, 7850.0, 0.01);
/// let sol = Problem::new(1.0, sec)
///     .elements(8)
///     .theory(Theory::Linear)
///     .clamp(End::Start)
///     .tip_force([0.0, -10.0, 0.0])
///     .analysis(Analysis::statics())
///     .solve()
///     .unwrap();
/// let exact = -10.0 / (3.0 * sec.e * sec.iz);
/// assert!((sol.tip()[1] - exact).abs() < 1e-10 * exact.abs());
/// assert_eq!(sol.variant, "linear_planar_static");
/// ```
#[derive(Clone)]
pub struct Problem {
    /// Beam length `L`.
    pub length: f64,
    /// Section constants.
    pub section: Section,
    /// Number of elements (with [`Problem::auto_mesh`]: the first, coarsest mesh of the
    /// doubling sequence).
    pub elements: usize,
    /// `Some(target)`: accuracy on request (`[mesh] elements = "auto"`, static analyses).
    /// The mesh is doubled from `elements` until the estimated relative discretisation error
    /// of the tip displacement is at most `target` (see [`crate::solve::refine`]).
    pub auto_mesh: Option<f64>,
    /// Basis.
    pub basis: BasisKind,
    /// Ratio of last to first element length (1 = uniform).
    pub grading: f64,
    /// Gauss points per element (`None`: degree + 1).
    pub quadrature: Option<usize>,
    /// Theory.
    pub theory: Theory,
    /// Gravity along -z (m/s^2).
    pub gravity: f64,
    /// Bending rotary inertia (torsional inertia is always kept).
    pub rotary_inertia: bool,
    /// Field set.
    pub fields: FieldsChoice,
    /// Prescribed end values and slopes.
    pub constraints: Vec<Constraint>,
    /// Point loads.
    pub point_loads: Vec<PointLoad>,
    /// Uniform distributed force `[fx, fy, fz]` per unit length.
    pub distributed: [f64; 3],
    /// Uniform distributed torque per unit length.
    pub distributed_torque: f64,
    /// Additional distributed load function.
    pub load_fn: Option<LoadFn>,
    /// The analysis.
    pub analysis: Analysis,
    /// The precision of the static tangent (`[analysis] tangent`; [`TangentPrecision`]).
    pub tangent: TangentPrecision,
}

/// The precision of the static tangent: its f64 values alone, or with the low parts of its
/// compensated scatter (`crate::assembly::Discretization::assemble_compensated`), which
/// the refinement's and GMRES's products read, so that Newton's corrections are those of the
/// assembled tangent beyond f64. On fine meshes that keeps the load steps after the first
/// quadratic down to the round-off floor (docs/BENCHMARKS.md, "Session 11";
/// [`crate::solve::newton::FloorAcceleration::dd_tangent`] has the measurements).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TangentPrecision {
    /// `"auto"`, the default: double-double where the mesh's round-off floor exceeds
    /// [`crate::solve::newton::DD_TANGENT_FLOOR`] (about 2800 uniform Hermite elements), f64
    /// below it, where the low parts would change nothing.
    #[default]
    Auto,
    /// `"f64"`: the f64 values alone on every mesh.
    F64,
    /// `"double-double"`: the low parts on every mesh.
    DoubleDouble,
}

impl std::fmt::Debug for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Problem")
            .field("length", &self.length)
            .field("section", &self.section)
            .field("elements", &self.elements)
            .field("auto_mesh", &self.auto_mesh)
            .field("basis", &self.basis)
            .field("theory", &self.theory)
            .field("constraints", &self.constraints)
            .field("point_loads", &self.point_loads)
            .field("analysis", &self.analysis)
            .finish_non_exhaustive()
    }
}

impl Problem {
    /// A free beam of the given length and section: 20 Hermite elements, enhanced theory,
    /// no loads, static analysis.
    pub fn new(length: f64, section: Section) -> Problem {
        Problem {
            length,
            section,
            elements: 20,
            auto_mesh: None,
            basis: BasisKind::Hermite,
            grading: 1.0,
            quadrature: None,
            theory: Theory::Enhanced,
            gravity: 0.0,
            rotary_inertia: true,
            fields: FieldsChoice::Auto,
            constraints: vec![],
            point_loads: vec![],
            distributed: [0.0; 3],
            distributed_torque: 0.0,
            load_fn: None,
            analysis: Analysis::statics(),
            tangent: TangentPrecision::Auto,
        }
    }

    /// Number of elements (after [`Problem::elements_auto`]: the first mesh of the sequence).
    pub fn elements(mut self, n: usize) -> Self {
        self.elements = n;
        self
    }
    /// Accuracy on request: refine the mesh (doubling from 2 elements; a later
    /// [`Problem::elements`] sets another start) until the estimated relative discretisation
    /// error of the tip displacement is at most `target` (static analyses only; see
    /// [`crate::solve::refine`]). The solution carries the estimate in `error_estimate`.
    pub fn elements_auto(mut self, target: f64) -> Self {
        self.auto_mesh = Some(target);
        self.elements = crate::solve::refine::START_ELEMENTS;
        self
    }
    /// Basis kind.
    pub fn basis(mut self, b: BasisKind) -> Self {
        self.basis = b;
        self
    }
    /// Mesh grading (last / first element length).
    pub fn grading(mut self, r: f64) -> Self {
        self.grading = r;
        self
    }
    /// Theory.
    pub fn theory(mut self, t: Theory) -> Self {
        self.theory = t;
        self
    }
    /// Gravity along -z.
    pub fn gravity(mut self, g: f64) -> Self {
        self.gravity = g;
        self
    }
    /// Switch bending rotary inertia on or off.
    pub fn rotary_inertia(mut self, on: bool) -> Self {
        self.rotary_inertia = on;
        self
    }
    /// Field set.
    pub fn fields(mut self, f: FieldsChoice) -> Self {
        self.fields = f;
        self
    }
    /// Gauss points per element.
    pub fn quadrature(mut self, n: usize) -> Self {
        self.quadrature = Some(n);
        self
    }
    /// Clamp an end: all fields and the slopes `v'`, `w'` zero.
    pub fn clamp(self, at: End) -> Self {
        self.fix(
            at,
            &[
                (Field::U, false),
                (Field::V, false),
                (Field::W, false),
                (Field::Gamma, false),
                (Field::V, true),
                (Field::W, true),
            ],
        )
    }
    /// Pin an end: all fields zero, slopes free.
    pub fn pin(self, at: End) -> Self {
        self.fix(
            at,
            &[
                (Field::U, false),
                (Field::V, false),
                (Field::W, false),
                (Field::Gamma, false),
            ],
        )
    }
    /// Fix fields (`false`) or slopes (`true`) at an end to zero.
    pub fn fix(mut self, at: End, what: &[(Field, bool)]) -> Self {
        for &(field, slope) in what {
            self.constraints.push(Constraint {
                at,
                field,
                slope,
                value: 0.0,
            });
        }
        self
    }
    /// Prescribe a field value or slope at an end.
    pub fn prescribe(mut self, at: End, field: Field, slope: bool, value: f64) -> Self {
        self.constraints.push(Constraint {
            at,
            field,
            slope,
            value,
        });
        self
    }
    /// Force at `s = L`.
    pub fn tip_force(self, force: [f64; 3]) -> Self {
        let l = self.length;
        self.point_load(PointLoad {
            s: l,
            force,
            moment: [0.0; 3],
            moment_kind: MomentKind::Dead,
        })
    }
    /// Dead moment (about fixed axes) at `s = L`.
    pub fn tip_moment(self, moment: [f64; 3]) -> Self {
        self.tip_moment_kind(moment, MomentKind::Dead)
    }
    /// Moment at `s = L` of the given kind.
    pub fn tip_moment_kind(self, moment: [f64; 3], moment_kind: MomentKind) -> Self {
        let l = self.length;
        self.point_load(PointLoad {
            s: l,
            force: [0.0; 3],
            moment,
            moment_kind,
        })
    }
    /// A point load.
    pub fn point_load(mut self, p: PointLoad) -> Self {
        self.point_loads.push(p);
        self
    }
    /// Uniform distributed force per unit length.
    pub fn distributed(mut self, f: [f64; 3]) -> Self {
        self.distributed = f;
        self
    }
    /// A distributed load function `s -> [f_u, f_v, f_w, m_gamma]`.
    pub fn load_fn(mut self, f: LoadFn) -> Self {
        self.load_fn = Some(f);
        self
    }
    /// The analysis.
    pub fn analysis(mut self, a: Analysis) -> Self {
        self.analysis = a;
        self
    }
    /// The precision of the static tangent ([`TangentPrecision`]).
    pub fn tangent(mut self, precision: TangentPrecision) -> Self {
        self.tangent = precision;
        self
    }

    /// Solves the problem (see [`crate::solve::solve`]).
    pub fn solve(&self) -> Result<crate::Solution> {
        crate::solve::solve(self)
    }

    /// Checks every number and option; messages name the scene key.
    pub fn validate(&self) -> Result<()> {
        // Positive inputs stay well inside the normal floating-point range (subnormal or
        // near-overflow values turn into zero or infinite stiffnesses downstream).
        let pos = |x: f64, key: &str| -> Result<()> {
            if x.is_finite() && (1e-100..=1e100).contains(&x) {
                Ok(())
            } else {
                Err(invalid(format!(
                    "`{key}` must be a positive finite number in [1e-100, 1e100], got {x}"
                )))
            }
        };
        let fin = |x: f64, key: &str| -> Result<()> {
            if x.is_finite() && x.abs() <= 1e100 {
                Ok(())
            } else {
                Err(invalid(format!(
                    "`{key}` must be a finite number in [-1e100, 1e100], got {x}"
                )))
            }
        };
        // A relative residual tolerance of 1 or more accepts the unloaded state as converged.
        let tol = |x: f64| -> Result<()> {
            if x.is_finite() && x > 0.0 && x < 1.0 {
                Ok(())
            } else {
                Err(invalid(format!(
                    "`analysis.tolerance` (a relative residual) must be in (0, 1), got {x}"
                )))
            }
        };
        pos(self.length, "beam.length")?;
        let s = &self.section;
        pos(s.e, "section.E")?;
        pos(s.g, "section.G")?;
        pos(s.a, "section.A")?;
        pos(s.iy, "section.Iy")?;
        pos(s.iz, "section.Iz")?;
        if let Some(j) = s.j {
            pos(j, "section.J")?;
            // St-Venant: the polar moment bounds the torsion constant (equal for a circle).
            if j > (s.iy + s.iz) * (1.0 + 1e-12) {
                return Err(invalid(format!(
                    "`section.J` = {j:e} exceeds `section.Iy` + `section.Iz` = {:e}: the St-Venant torsion constant is at most the polar moment (equal for a circle or a tube)",
                    s.iy + s.iz
                )));
            }
        }
        if !(s.rho == 0.0 || (s.rho.is_finite() && (1e-100..=1e100).contains(&s.rho))) {
            return Err(invalid(format!(
                "`section.rho` must be 0 or a positive finite number in [1e-100, 1e100], got {}",
                s.rho
            )));
        }
        if self.elements == 0 {
            return Err(invalid("`mesh.elements` must be at least 1"));
        }
        if self.elements > 50_000_000 {
            return Err(invalid("`mesh.elements` must be at most 50000000"));
        }
        // `[mesh] elements = "auto"`: target, start mesh and analysis kind.
        crate::solve::refine::validate(self)?;
        if let BasisKind::BSpline { degree } = self.basis {
            if !(2..=8).contains(&degree) {
                return Err(invalid(format!(
                    "`mesh.degree` must be in 2..=8 for basis = \"bspline\", got {degree}"
                )));
            }
            if self.elements < 2 {
                return Err(invalid(
                    "`mesh.elements` must be at least 2 for basis = \"bspline\"",
                ));
            }
        }
        if !(self.grading.is_finite() && (1e-6..=1e6).contains(&self.grading)) {
            return Err(invalid(format!(
                "`mesh.grading` must be in [1e-6, 1e6], got {:e}",
                self.grading
            )));
        }
        // The element stiffnesses and masses must be representable: no overflow to inf, no
        // underflow to 0 (a singular tangent), on the shortest and the longest element.
        let g = self.grading.max(1.0 / self.grading);
        let (h_min, h_max) = (self.length / (self.elements as f64 * g), self.length);
        for h in [h_min, h_max] {
            let mut scales = vec![
                (s.e * s.a / h, "`section.E` x `section.A` / h"),
                (s.e * s.iy / h.powi(3), "`section.E` x `section.Iy` / h^3"),
                (s.e * s.iz / h.powi(3), "`section.E` x `section.Iz` / h^3"),
                (
                    s.g * s.torsion_constant() / h,
                    "`section.G` x `section.J` (default `section.Iy` + `section.Iz`) / h",
                ),
            ];
            if s.rho > 0.0 {
                scales.push((s.rho * s.a * h, "`section.rho` x `section.A` x h"));
                scales.push((
                    s.rho * (s.iy + s.iz) * h,
                    "`section.rho` x (`section.Iy` + `section.Iz`) x h",
                ));
            }
            for (x, what) in scales {
                if !(x.is_finite() && (1e-300..=1e300).contains(&x)) {
                    return Err(invalid(format!(
                        "{what} = {x:e} is outside [1e-300, 1e300] on this mesh (element lengths h from {h_min:e} to {h_max:e}: `beam.length`, `mesh.elements`, `mesh.grading`); rescale the units"
                    )));
                }
            }
        }
        if let Some(q) = self.quadrature {
            // Fewer points leave the stiffness (or, where the analysis uses it, the mass)
            // singular: see `BasisKind::min_quadrature` and `min_quadrature_mass`.
            let mass = !matches!(self.analysis, Analysis::Static { .. });
            let min = if mass {
                self.basis.min_quadrature_mass(self.elements)
            } else {
                self.basis.min_quadrature(self.elements)
            };
            if !(min..=20).contains(&q) {
                let basis = match self.basis {
                    BasisKind::Hermite => "basis = \"hermite\"".to_string(),
                    BasisKind::BSpline { degree } => {
                        format!("basis = \"bspline\", degree = {degree}")
                    }
                };
                let matrix = if mass {
                    "stiffness or mass"
                } else {
                    "stiffness"
                };
                return Err(invalid(format!(
                    "`mesh.quadrature` must be in {min}..=20 for {basis} on {} elements in a {} analysis (fewer Gauss points per element leave the {matrix} singular), got {q}",
                    self.elements,
                    self.analysis.name()
                )));
            }
        }
        fin(self.gravity, "model.gravity")?;
        for (i, c) in self.constraints.iter().enumerate() {
            fin(c.value, "bc.values")?;
            let twice = self.constraints[..i].iter().find(|d| {
                d.at == c.at && d.field == c.field && d.slope == c.slope && d.value != c.value
            });
            if let Some(d) = twice {
                return Err(invalid(format!(
                    "`bc`: {}{} at the {} end is fixed twice with different values ({} and {}); fix it once",
                    c.field.name(),
                    if c.slope { "'" } else { "" },
                    if c.at == End::Start { "start" } else { "end" },
                    d.value,
                    c.value
                )));
            }
        }
        for p in &self.point_loads {
            if !(p.s.is_finite() && p.s >= 0.0 && p.s <= self.length) {
                return Err(invalid(format!(
                    "`load.at` must be \"start\", \"end\" or a number in [0, {}], got {}",
                    self.length, p.s
                )));
            }
            for x in p.force {
                fin(x, "load.force")?;
            }
            for x in p.moment {
                fin(x, "load.moment")?;
            }
        }
        for x in self.distributed {
            fin(x, "load.distributed")?;
        }
        fin(self.distributed_torque, "load.distributed_torque")?;
        match self.analysis {
            Analysis::Static {
                steps,
                tolerance,
                max_iterations,
            } => {
                if !(1..=1_000_000).contains(&steps) {
                    return Err(invalid(format!(
                        "`analysis.steps` must be in 1..=1000000, got {steps}"
                    )));
                }
                tol(tolerance)?;
                if !(1..=10_000).contains(&max_iterations) {
                    return Err(invalid(format!(
                        "`analysis.max_iterations` must be in 1..=10000, got {max_iterations}"
                    )));
                }
            }
            Analysis::Dynamic {
                dt,
                t_end,
                rho_inf,
                tolerance,
                ..
            } => {
                pos(dt, "analysis.dt")?;
                pos(t_end, "analysis.t_end")?;
                tol(tolerance)?;
                if !(0.0..=1.0).contains(&rho_inf) {
                    return Err(invalid(format!(
                        "`analysis.rho_inf` must be in [0, 1], got {rho_inf}"
                    )));
                }
                if t_end < dt {
                    return Err(invalid(format!(
                        "`analysis.t_end` = {t_end} must be at least `analysis.dt` = {dt} (one time step)"
                    )));
                }
                if t_end / dt > 1e7 {
                    return Err(invalid(format!(
                        "`analysis.t_end` / `analysis.dt` must be at most 1e7 steps, got {:e}",
                        t_end / dt
                    )));
                }
                if s.rho <= 0.0 {
                    return Err(invalid(
                        "`section.rho` must be positive for a dynamic analysis (it needs mass), got 0",
                    ));
                }
            }
            Analysis::Modal {
                modes, tolerance, ..
            } => {
                if modes == 0 {
                    return Err(invalid("`analysis.modes` must be at least 1"));
                }
                tol(tolerance)?;
                if s.rho <= 0.0 {
                    return Err(invalid(
                        "`section.rho` must be positive for a modal analysis (it needs mass), got 0",
                    ));
                }
            }
            Analysis::Stability {
                max_load_factor,
                steps,
                tolerance,
            } => {
                pos(max_load_factor, "analysis.max_load_factor")?;
                if steps == 0 {
                    return Err(invalid("`analysis.steps` must be at least 1"));
                }
                if steps > 1_000_000 {
                    return Err(invalid("`analysis.steps` must be at most 1000000"));
                }
                tol(tolerance)?;
                if s.rho <= 0.0 {
                    return Err(invalid(
                        "`section.rho` must be positive for a stability analysis (it needs mass: flutter is K x = omega^2 M x with a complex omega^2), got 0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks that the boundary conditions remove every rigid-body motion of the fields in
    /// use (needed for statics; a free beam is fine for dynamics and modal analysis).
    pub fn check_restrained(&self, three_d: bool) -> Result<()> {
        let has = |f: Field, slope: bool, at: End| {
            self.constraints
                .iter()
                .any(|c| c.field == f && c.slope == slope && c.at == at)
        };
        let mut missing = vec![];
        for f in [Field::U, Field::Gamma] {
            if (f == Field::U || three_d) && !has(f, false, End::Start) && !has(f, false, End::End)
            {
                missing.push(format!("{} (fix it at one end)", f.name()));
            }
        }
        for f in [Field::V, Field::W] {
            if f == Field::W && !three_d {
                continue;
            }
            // rigid motion a + b s: constraints v(0) -> (1, 0), v'(0), v'(L) -> (0, 1), v(L) -> (1, L)
            let vals =
                usize::from(has(f, false, End::Start)) + usize::from(has(f, false, End::End));
            let slopes = has(f, true, End::Start) || has(f, true, End::End);
            if !(vals >= 2 || (vals >= 1 && slopes)) {
                missing.push(format!(
                    "{} (needs its value at both ends, or value and slope)",
                    f.name()
                ));
            }
        }
        if missing.is_empty() {
            Ok(())
        } else {
            Err(invalid(format!(
                "`bc`: the beam is not restrained against rigid motion in {}; a static solve needs e.g. [[bc]] at = \"start\" kind = \"clamped\"",
                missing.join(", ")
            )))
        }
    }

    /// Whether anything excites `w` or `gamma` (then the 3D fields are needed).
    pub fn excites_out_of_plane(&self) -> bool {
        let nz = |x: f64| x != 0.0;
        self.gravity != 0.0
            || self.load_fn.is_some()
            || nz(self.distributed[2])
            || nz(self.distributed_torque)
            || self
                .point_loads
                .iter()
                .any(|p| nz(p.force[2]) || nz(p.moment[0]) || nz(p.moment[1]))
            || self
                .constraints
                .iter()
                .any(|c| matches!(c.field, Field::W | Field::Gamma) && nz(c.value))
    }

    /// Whether the 3D fields are used (see [`FieldsChoice`]).
    pub fn is_3d(&self) -> Result<bool> {
        match self.fields {
            FieldsChoice::ThreeD => Ok(true),
            FieldsChoice::Planar => {
                if self.excites_out_of_plane() {
                    Err(invalid("`model.fields = \"planar\"` but a load, gravity or boundary condition excites w or gamma; use \"3d\" or \"auto\""))
                } else {
                    Ok(false)
                }
            }
            // Modal and stability analyses look at every mode family (a planar load can
            // buckle or flutter out of its plane).
            FieldsChoice::Auto => Ok(self.excites_out_of_plane()
                || matches!(
                    self.analysis,
                    Analysis::Modal { .. } | Analysis::Stability { .. }
                )),
        }
    }

    /// Name of the smallest kernel variant that represents the problem (static analyses
    /// pick `_static`; dynamic, modal and stability analyses need the mass: `_dynamic`).
    pub fn variant_name(&self) -> Result<String> {
        let fields = if self.is_3d()? { "3d" } else { "planar" };
        let inertia = if matches!(self.analysis, Analysis::Static { .. }) {
            "static"
        } else {
            "dynamic"
        };
        Ok(format!("{}_{}_{}", self.theory.name(), fields, inertia))
    }
}

/// Finds an emitted kernel by name or alias.
pub fn find_kernel(name: &str) -> Result<&'static dyn PointKernel> {
    for k in crate::generated::KERNELS {
        let info = k.info();
        if info.name == name || info.aliases.contains(&name) {
            return Ok(*k);
        }
    }
    let mut names: Vec<&str> = vec![];
    for k in crate::generated::KERNELS {
        names.push(k.info().name);
        names.extend(k.info().aliases.iter());
    }
    Err(Error::UnknownVariant {
        name: name.to_string(),
        available: names.join(", "),
    })
}
