//! Print the derived weak and strong forms, or write `generated/equations.{tex,json}`.
//!
//! `cargo run -p enbeam-derive --example equations [-- --write DIR]`

use enbeam_derive::beam::{self, Fields, Theory};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--write") {
        let dir =
            std::path::PathBuf::from(args.get(i + 1).map(String::as_str).unwrap_or("generated"));
        std::fs::create_dir_all(&dir).expect("create output directory");
        std::fs::write(dir.join("equations.tex"), beam::equations_latex()).expect("write tex");
        std::fs::write(dir.join("equations.json"), beam::equations_json()).expect("write json");
        return;
    }
    for theory in Theory::ALL {
        for fields in Fields::ALL {
            let t0 = std::time::Instant::now();
            let wf = beam::weak_form(theory, fields).expect("weak form");
            let sf = beam::strong_form(&wf).expect("strong form");
            let dt = t0.elapsed();
            println!("== {} {} ({:?})", theory.name(), fields.name(), dt);
            for (j, e) in &wf.stresses {
                let s = e.to_string();
                println!(
                    "N_{} = {}",
                    j.name(),
                    if s.len() > 300 {
                        format!("<{} chars>", s.len())
                    } else {
                        s
                    }
                );
            }
            for (j, e) in &wf.inertia {
                let s = e.to_string();
                println!(
                    "F_{} = {}",
                    j.name(),
                    if s.len() > 300 {
                        format!("<{} chars>", s.len())
                    } else {
                        s
                    }
                );
            }
            for (n, e) in sf.named() {
                let s = e.to_string();
                println!(
                    "{n} = {}",
                    if s.len() > 300 {
                        format!("<{} chars>", s.len())
                    } else {
                        s
                    }
                );
            }
        }
    }
}
