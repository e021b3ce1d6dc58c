//! Meshes on `[0, L]`: uniform or geometrically graded.

use crate::error::{invalid, Result};

/// Node coordinates of a 1D mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Beam length `L`.
    pub length: f64,
    /// Node coordinates, `nodes[0] = 0`, `nodes[n] = L`, strictly increasing.
    pub nodes: Vec<f64>,
}

impl Mesh {
    /// `elements` equal elements on `[0, length]`.
    ///
    /// ```
    /// let m = enbeam_numerics::mesh::Mesh::uniform(2.0, 4).unwrap();
    /// assert_eq!(m.nodes, vec![0.0, 0.5, 1.0, 1.5, 2.0]);
    /// ```
    pub fn uniform(length: f64, elements: usize) -> Result<Mesh> {
        Mesh::graded(length, elements, 1.0)
    }

    /// Geometrically graded mesh: the last element is `ratio` times as long as the first.
    pub fn graded(length: f64, elements: usize, ratio: f64) -> Result<Mesh> {
        if !(length.is_finite() && length > 0.0) {
            return Err(invalid(format!(
                "beam.length must be a positive finite number, got {length}"
            )));
        }
        if elements == 0 {
            return Err(invalid("mesh.elements must be at least 1"));
        }
        if !(ratio.is_finite() && ratio > 0.0) {
            return Err(invalid(format!(
                "mesh.grading must be a positive finite number, got {ratio}"
            )));
        }
        let n = elements;
        let q = if n > 1 {
            ratio.powf(1.0 / (n as f64 - 1.0))
        } else {
            1.0
        };
        let mut h: Vec<f64> = (0..n).map(|i| q.powi(i as i32)).collect();
        let total: f64 = h.iter().sum();
        h.iter_mut().for_each(|x| *x *= length / total);
        let mut nodes = Vec::with_capacity(n + 1);
        if ratio == 1.0 {
            // Uniform: each node to within an ulp of `L i / n` (a running sum would carry
            // `eps sqrt(i) s` and make the element lengths differ by far more than an ulp).
            nodes.extend((0..n).map(|i| length * (i as f64 / n as f64)));
        } else {
            let mut s = 0.0;
            nodes.push(0.0);
            for x in &h[..n - 1] {
                s += x;
                nodes.push(s);
            }
        }
        nodes.push(length);
        Ok(Mesh { length, nodes })
    }

    /// Number of elements.
    pub fn elements(&self) -> usize {
        self.nodes.len() - 1
    }

    /// Smallest element length.
    pub fn h_min(&self) -> f64 {
        self.nodes
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
    }
}
