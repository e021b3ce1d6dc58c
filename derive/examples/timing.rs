//! Rough timing of the derivation stages (the criterion bench is `benches/derive.rs`).
use enbeam_derive::beam::{self, report, Fields, Theory};
use std::time::Instant;

fn main() {
    let t = Instant::now();
    let wf = beam::weak_form(Theory::Enhanced, Fields::Spatial).unwrap();
    println!("enhanced 3d weak (cold): {:?}", t.elapsed());
    let _ = wf;
    let t = Instant::now();
    let all = report::derive_all();
    println!("all weak+strong: {:?}", t.elapsed());
    for d in &all {
        let t = Instant::now();
        let e = d.strong.expanded();
        let t1 = t.elapsed();
        let t = Instant::now();
        let n: usize = e.named().iter().map(|(_, x)| x.to_string().len()).sum();
        println!(
            "{} {}: expand {:?}, print {:?} ({n} chars)",
            d.weak.theory.name(),
            d.weak.fields.name(),
            t1,
            t.elapsed()
        );
    }
}
