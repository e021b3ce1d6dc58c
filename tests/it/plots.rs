//! The plots of `enbeam solve` (plot.png, plot.svg) and the mode shapes that modal runs
//! write into fields.csv and beam.vtk.

use std::path::{Path, PathBuf};

use enbeam::output::{self, plot};
use enbeam::scene::Scene;
use enbeam::Solution;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("enbeam-plots-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Solves a scene of `scenes/` and writes its outputs into a fresh directory.
fn run(scene: &str) -> (Solution, PathBuf) {
    run_text(
        scene,
        &std::fs::read_to_string(format!("scenes/{scene}.toml")).unwrap(),
    )
}

fn run_text(name: &str, scene: &str) -> (Solution, PathBuf) {
    let sol = Scene::parse(scene).unwrap().problem.solve().unwrap();
    let dir = tmp(name);
    output::write_all(&sol, &dir).unwrap();
    (sol, dir)
}

fn check_png(path: &Path) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut rd = dec.read_info().unwrap();
    let mut buf = vec![0; rd.output_buffer_size()];
    let info = rd.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), plot::SIZE, "{}", path.display());
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let px = &buf[..info.buffer_size()];
    // Not blank: text, axes and curves put dark and coloured pixels on the white page.
    let dark = px.chunks(3).filter(|c| c.iter().all(|&v| v < 80)).count();
    let coloured = px
        .chunks(3)
        .filter(|c| c.iter().max().unwrap() - c.iter().min().unwrap() > 100)
        .count();
    assert!(dark > 2000, "{dark} dark pixels in {}", path.display());
    assert!(coloured > 1000, "{coloured} coloured pixels");
}

fn svg(dir: &Path) -> String {
    let s = std::fs::read_to_string(dir.join("plot.svg")).unwrap();
    assert!(s.starts_with("<svg"), "{}", &s[..s.len().min(200)]);
    assert!(s.contains(&format!(
        "width=\"{}\" height=\"{}\"",
        plot::SIZE.0,
        plot::SIZE.1
    )));
    s
}

/// The contents of the SVG's `<text>` elements.
fn texts(svg: &str) -> Vec<String> {
    svg.split("</text>")
        .filter(|t| t.contains("<text"))
        .filter_map(|t| t.rsplit('>').next())
        .map(|t| t.trim().to_string())
        .collect()
}

fn has(svg: &str, text: &str) {
    let all = texts(svg);
    assert!(
        all.iter().any(|t| t == text),
        "plot.svg has no text element {text:?}: {all:?}"
    );
}

/// Tick values: at least `n` numeric `<text>` elements.
fn ticks(svg: &str, n: usize) {
    let count = texts(svg)
        .iter()
        .filter(|t| t.parse::<f64>().is_ok())
        .count();
    assert!(count >= n, "{count} numeric labels");
}

const STATIC_HEADER: &str = "s,u,v,w,gamma,e,kappa_x,kappa_y,kappa_z,N,Mx,My,Mz";

#[test]
fn static_plot_and_unchanged_fields() {
    let (sol, dir) = run("default");
    check_png(&dir.join("plot.png"));
    let s = svg(&dir);
    has(&s, &format!("Deformed centre line: {}", sol.variant));
    has(&s, "x + u [m]");
    has(&s, "displacement of the centre line [m]");
    let tip = sol.tip();
    has(&s, &format!("v (y), tip {:.3e} m", tip[1]));
    has(&s, &format!("w (z), tip {:.3e} m", tip[2]));
    ticks(&s, 10);
    let csv = std::fs::read_to_string(dir.join("fields.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), STATIC_HEADER);
    assert!(csv.lines().skip(1).all(|l| l.split(',').count() == 13));
    let vtk = std::fs::read_to_string(dir.join("beam.vtk")).unwrap();
    assert!(!vtk.contains("mode_"));
    assert_eq!(vtk.matches("VECTORS ").count(), 1);
}

#[test]
fn dynamic_plot_has_three_panels() {
    // scenes/dynamic.toml in 3D (it runs planar by itself), so every field moves.
    let text = std::fs::read_to_string("scenes/dynamic.toml")
        .unwrap()
        .replace("[model]\n", "[model]\nfields = \"3d\"\n")
        .replace(
            "force = [0.0, -20.0, 0.0]",
            "force = [0.0, -20.0, -10.0]\nmoment = [2.0, 0.0, 0.0]",
        );
    let (sol, dir) = run_text("dynamic3d", &text);
    assert!(sol.variant.contains("3d"), "{}", sol.variant);
    check_png(&dir.join("plot.png"));
    let s = svg(&dir);
    has(
        &s,
        &format!("Tip displacement and twist against time: {}", sol.variant),
    );
    assert_eq!(texts(&s).iter().filter(|t| *t == "time t [s]").count(), 3);
    has(&s, "tip displacement [m]");
    has(&s, "tip axial displ. [m]");
    has(&s, "tip twist [rad]");
    for l in ["u (x)", "v (y)", "w (z)", "gamma (twist about x)"] {
        has(&s, l);
    }
    ticks(&s, 30);
    let csv = std::fs::read_to_string(dir.join("fields.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), STATIC_HEADER);
}

#[test]
fn planar_dynamic_plot_leaves_out_w_and_gamma() {
    let (sol, dir) = run("dynamic");
    assert!(sol.variant.contains("planar"), "{}", sol.variant);
    check_png(&dir.join("plot.png"));
    let s = svg(&dir);
    has(
        &s,
        &format!(
            "Tip displacement against time (planar: w = gamma = 0): {}",
            sol.variant
        ),
    );
    assert_eq!(texts(&s).iter().filter(|t| *t == "time t [s]").count(), 2);
    has(&s, "u (x)");
    has(&s, "v (y)");
    assert!(!texts(&s)
        .iter()
        .any(|t| t == "w (z)" || t.starts_with("gamma")));
    let csv = std::fs::read_to_string(dir.join("fields.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), STATIC_HEADER);
}

#[test]
fn modal_plot_and_mode_shapes() {
    let (sol, dir) = run("modal");
    let n = sol.modes.len();
    assert_eq!(n, 8);
    check_png(&dir.join("plot.png"));
    let s = svg(&dir);
    has(
        &s,
        &format!(
            "Mode shapes (normalised, largest displacement = 1): {}",
            sol.variant
        ),
    );
    has(&s, "arc length s [m]");
    has(&s, "normalised mode shape [-]");
    for k in 0..6 {
        let w = sol.modes[k].omega.0;
        let label = format!("{:.2} rad/s, {:.2} Hz", w, w / std::f64::consts::TAU);
        let entry = texts(&s)
            .into_iter()
            .find(|t| t.starts_with(&format!("mode {} (", k + 1)));
        assert!(
            entry.as_ref().is_some_and(|e| e.ends_with(&label)),
            "legend entry of mode {}: {entry:?}, want {label}",
            k + 1
        );
    }
    assert!(
        !texts(&s).iter().any(|t| t.starts_with("mode 7 (")),
        "at most six modes are drawn"
    );
    ticks(&s, 10);

    // fields.csv: the 13 columns, then u, v, w, gamma of every mode.
    let csv = std::fs::read_to_string(dir.join("fields.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[..13].join(","), STATIC_HEADER);
    assert_eq!(header.len(), 13 + 4 * n);
    for k in 1..=n {
        let at = 13 + 4 * (k - 1);
        assert_eq!(
            header[at..at + 4],
            [
                format!("mode{k}_u"),
                format!("mode{k}_v"),
                format!("mode{k}_w"),
                format!("mode{k}_gamma")
            ]
        );
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let ss = output::samples(&sol);
    assert_eq!(rows.len(), ss.len());
    // Independent normalisation: divide by the signed displacement component of largest
    // magnitude over the sampled points.
    for k in 0..n {
        let raw: Vec<[f64; 4]> = ss.iter().map(|&s| sol.mode_at(k, s)).collect();
        let c = raw
            .iter()
            .flat_map(|f| f[..3].iter().copied())
            .fold(0.0f64, |a, x| if x.abs() > a.abs() { x } else { a });
        assert!(c != 0.0, "mode {} has no displacement", k + 1);
        let mut largest = 0.0f64;
        for (i, (row, f)) in rows.iter().zip(&raw).enumerate() {
            assert!((row[0] - ss[i]).abs() <= 1e-9 * sol.length());
            for j in 0..4 {
                let want = f[j] / c;
                let got = row[13 + 4 * k + j];
                if k == 0 {
                    assert!(
                        (got - want).abs() <= 1e-12,
                        "mode 1 {} at s = {}: {got} vs {want}",
                        ["u", "v", "w", "gamma"][j],
                        ss[i]
                    );
                }
                if j < 3 {
                    largest = largest.max(got);
                }
            }
            assert!(row[13 + 4 * k..13 + 4 * k + 3]
                .iter()
                .all(|x| x.abs() <= 1.0 + 1e-15));
        }
        assert_eq!(largest, 1.0, "mode {}: largest displacement is 1", k + 1);
    }

    // beam.vtk: the static arrays, then one vector array (and its twist) per mode.
    let vtk = std::fs::read_to_string(dir.join("beam.vtk")).unwrap();
    let npts = ss.len();
    assert!(vtk.contains(&format!("POINT_DATA {npts}\nVECTORS displacement double\n")));
    assert_eq!(vtk.matches("VECTORS mode_").count(), n);
    assert_eq!(vtk.matches("SCALARS mode_").count(), n);
    for k in 0..n {
        let name = output::modes::vtk_name(&sol, k);
        assert!(name.starts_with(&format!("mode_{}_omega_", k + 1)));
        assert!(!name.contains(char::is_whitespace));
        let head = format!("VECTORS {name} double\n");
        let at = vtk.find(&head).unwrap_or_else(|| panic!("no {head}")) + head.len();
        let vals: Vec<Vec<f64>> = vtk[at..]
            .lines()
            .take(npts)
            .map(|l| l.split(' ').map(|x| x.parse().unwrap()).collect())
            .collect();
        assert!(vals.iter().all(|v| v.len() == 3));
        let csv_first = &rows[npts / 2][13 + 4 * k..13 + 4 * k + 3];
        for j in 0..3 {
            assert!((vals[npts / 2][j] - csv_first[j]).abs() <= 1e-9);
        }
        assert!(vtk.contains(&format!(
            "SCALARS mode_{}_twist double 1\nLOOKUP_TABLE default\n",
            k + 1
        )));
    }
    let f = sol.modes[0].omega.0;
    assert!(output::modes::vtk_name(&sol, 0).ends_with(&format!("{f:.2}")));
}

#[test]
fn compare_svg_still_renders_with_the_embedded_font() {
    // compare.svg measures its text with the same registered font.
    let sc = Scene::from_file(Path::new("scenes/cantilever.toml")).unwrap();
    let c = enbeam::compare::compare(&sc.problem, &[enbeam::Theory::Linear], &[1.0]).unwrap();
    let s = output::compare::compare_svg(&c, "cantilever").unwrap();
    assert!(texts(&s)
        .iter()
        .any(|t| t == "load factor (loads x factor) [-]"));
}
