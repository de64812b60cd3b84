//! Symbolic 3-vectors and 3 × 3 matrices over a [`Graph`].

use super::{Graph, Id};

/// A symbolic 3-vector.
pub type Vec3 = [Id; 3];
/// A symbolic row-major 3 × 3 matrix.
pub type Mat3 = [[Id; 3]; 3];

impl Graph {
    pub fn vec3_const(&mut self, v: [f64; 3]) -> Vec3 {
        v.map(|x| self.constant(x))
    }

    pub fn mat3_const(&mut self, m: [[f64; 3]; 3]) -> Mat3 {
        m.map(|row| row.map(|x| self.constant(x)))
    }

    pub fn vec_add(&mut self, a: Vec3, b: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| self.add(a[i], b[i]))
    }

    pub fn vec_sub(&mut self, a: Vec3, b: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| self.sub(a[i], b[i]))
    }

    pub fn vec_scale(&mut self, s: Id, a: Vec3) -> Vec3 {
        a.map(|x| self.mul(s, x))
    }

    pub fn dot(&mut self, a: Vec3, b: Vec3) -> Id {
        let t = [0, 1, 2].map(|i| self.mul(a[i], b[i]));
        self.sum(t)
    }

    pub fn cross(&mut self, a: Vec3, b: Vec3) -> Vec3 {
        let mut c = [a[0]; 3];
        for (i, ci) in c.iter_mut().enumerate() {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let p = self.mul(a[j], b[k]);
            let n = self.mul(a[k], b[j]);
            *ci = self.sub(p, n);
        }
        c
    }

    /// `m * v`.
    pub fn mat_vec(&mut self, m: &Mat3, v: Vec3) -> Vec3 {
        [0, 1, 2].map(|i| self.dot(m[i], v))
    }

    /// `mᵀ * v`.
    pub fn mat_t_vec(&mut self, m: &Mat3, v: Vec3) -> Vec3 {
        let t = transpose(m);
        self.mat_vec(&t, v)
    }

    /// `a * b`.
    pub fn mat_mul(&mut self, a: &Mat3, b: &Mat3) -> Mat3 {
        let bt = transpose(b);
        [0, 1, 2].map(|i| [0, 1, 2].map(|j| self.dot(a[i], bt[j])))
    }
}

/// Transpose of a symbolic matrix (no new nodes).
pub fn transpose(m: &Mat3) -> Mat3 {
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[j][i]))
}
