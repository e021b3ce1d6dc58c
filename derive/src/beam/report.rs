//! LaTeX and JSON of the equations (`generated/equations.tex`, `generated/equations.json`).

/// The JSON array of every theory and field set (filled in below).
pub fn equations_json() -> String {
    String::from("[]\n")
}

/// The standalone LaTeX document of the equations (filled in below).
pub fn equations_latex() -> String {
    String::new()
}
