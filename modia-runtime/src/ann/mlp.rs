//! Dense feed-forward networks (multi-layer perceptrons) with Flux
//! conventions: layer `l` maps `x` to `σ(W x + b)` with `W` of shape out×in.

use super::Activation;
use crate::Scalar;
use crate::slots::{Slot, Weights};
use arrayvec::ArrayVec;
use rand::{RngExt, SeedableRng};

/// The widest layer an [`Mlp`] supports; layers live on the stack.
pub const MAX_WIDTH: usize = 64;

/// The most layers an [`Mlp`] has (backpropagation keeps them all on the stack).
pub const MAX_LAYERS: usize = 16;

/// One value per unit of every layer, on the stack.
type Units = ArrayVec<f64, { MAX_WIDTH * MAX_LAYERS }>;

/// A fixed affine map `y = (x − offset) · scale` applied to inputs (or, as
/// `y = x / scale + offset`, to outputs), so that raw physical quantities
/// reach the network at a sensible size. Not trained.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scaling {
    /// Subtracted from each input (added to each output).
    pub offset: Vec<f64>,
    /// Multiplies each input (divides each output).
    pub scale: Vec<f64>,
}

/// A dense network: layer sizes, activations, optional scalings, and the
/// seed of its Glorot-uniform initial weights.
///
/// The weights are not stored here: they are a slice of the model's flat
/// parameter vector, laid out layer by layer as `W` (row-major, `W[out][in]`)
/// then `b`, so they can be differentiated like any parameter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mlp {
    sizes: Vec<usize>,
    activations: Vec<Activation>,
    input_scaling: Option<Scaling>,
    output_scaling: Option<Scaling>,
    seed: u64,
}

/// Why a network specification was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MlpError(pub String);

impl std::fmt::Display for MlpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MlpError {}

impl Mlp {
    /// A network with layer sizes `sizes` (inputs first, outputs last) and
    /// one activation per layer, e.g. `[9, 10, 10, 2]` with
    /// `[Relu, Relu, Identity]` (the paper's network, 232 weights).
    pub fn new(sizes: &[usize], activations: &[Activation]) -> Result<Mlp, MlpError> {
        if sizes.len() < 2 {
            return Err(MlpError(format!(
                "a network needs at least an input and an output size, got {sizes:?}"
            )));
        }
        if activations.len() != sizes.len() - 1 {
            return Err(MlpError(format!(
                "{} layers need {} activations, got {}",
                sizes.len() - 1,
                sizes.len() - 1,
                activations.len()
            )));
        }
        if sizes.len() > MAX_LAYERS + 1 {
            return Err(MlpError(format!(
                "{} layers are more than the {MAX_LAYERS} supported",
                sizes.len() - 1
            )));
        }
        if let Some(&w) = sizes.iter().find(|&&w| w == 0 || w > MAX_WIDTH) {
            return Err(MlpError(format!(
                "layer width {w} is outside 1..={MAX_WIDTH}"
            )));
        }
        Ok(Mlp {
            sizes: sizes.to_vec(),
            activations: activations.to_vec(),
            input_scaling: None,
            output_scaling: None,
            seed: 0,
        })
    }

    /// The seed of the initial weights.
    pub fn with_seed(mut self, seed: u64) -> Mlp {
        self.seed = seed;
        self
    }

    /// Scales the inputs by `(x − offset) · scale` before the first layer.
    pub fn with_input_scaling(mut self, scaling: Scaling) -> Result<Mlp, MlpError> {
        check_scaling(&scaling, self.sizes[0], "input")?;
        self.input_scaling = Some(scaling);
        Ok(self)
    }

    /// Maps the last layer's values `y` to `y / scale + offset`.
    pub fn with_output_scaling(mut self, scaling: Scaling) -> Result<Mlp, MlpError> {
        check_scaling(
            &scaling,
            *self.sizes.last().expect("two sizes or more"),
            "output",
        )?;
        self.output_scaling = Some(scaling);
        Ok(self)
    }

    /// Layer sizes, inputs first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The inputs after the input scaling, as the first layer sees them.
    fn scaled_inputs<T: Scalar>(&self, inputs: &[T]) -> ArrayVec<T, MAX_WIDTH> {
        match &self.input_scaling {
            Some(s) => inputs
                .iter()
                .zip(s.offset.iter().zip(&s.scale))
                .map(|(&x, (&o, &c))| (x - o) * c)
                .collect(),
            None => inputs.iter().copied().collect(),
        }
    }

    /// `(inputs, outputs)` of each layer.
    fn layers(&self) -> impl Iterator<Item = (usize, usize, Activation)> + '_ {
        self.sizes
            .windows(2)
            .zip(&self.activations)
            .map(|(w, &a)| (w[0], w[1], a))
    }
}

fn check_scaling(s: &Scaling, n: usize, what: &str) -> Result<(), MlpError> {
    if s.offset.len() != n || s.scale.len() != n {
        return Err(MlpError(format!(
            "the {what} scaling has {} offsets and {} scales for {n} {what}s",
            s.offset.len(),
            s.scale.len()
        )));
    }
    if let Some(k) = s.offset.iter().position(|o| !o.is_finite()) {
        return Err(MlpError(format!(
            "the {what} scaling's offset {k} is {}; offsets must be finite",
            s.offset[k]
        )));
    }
    if let Some(k) = s.scale.iter().position(|&c| c == 0.0 || !c.is_finite()) {
        return Err(MlpError(format!(
            "the {what} scaling's scale {k} is {}; scales must be finite and non-zero",
            s.scale[k]
        )));
    }
    Ok(())
}

impl Slot for Mlp {
    fn n_inputs(&self) -> usize {
        self.sizes[0]
    }

    fn n_outputs(&self) -> usize {
        *self.sizes.last().expect("two sizes or more")
    }

    fn n_weights(&self) -> usize {
        self.layers().map(|(i, o, _)| o * i + o).sum()
    }

    fn needs_physics(&self) -> bool {
        false
    }

    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        let mut a = self.scaled_inputs(inputs);
        let mut start = 0;
        for (n_in, n_out, act) in self.layers() {
            let biases = weights.part(start + n_out * n_in..start + n_out * n_in + n_out);
            let next: ArrayVec<T, MAX_WIDTH> = (0..n_out)
                .zip(biases.values())
                .map(|(o, bias)| {
                    let row = weights.part(start + o * n_in..start + (o + 1) * n_in);
                    act.apply(row.values().zip(&a).fold(bias, |z, (wi, &xi)| z + wi * xi))
                })
                .collect();
            start += n_out * n_in + n_out;
            a = next;
        }
        match &self.output_scaling {
            Some(s) => {
                for ((y, &x), (&o, &c)) in outputs
                    .iter_mut()
                    .zip(&a)
                    .zip(s.offset.iter().zip(&s.scale))
                {
                    *y = x / c + o;
                }
            }
            None => outputs.copy_from_slice(&a),
        }
    }

    fn weight_names(&self, slot: &str) -> Vec<String> {
        let mut names = Vec::with_capacity(self.n_weights());
        for (l, (n_in, n_out, _)) in self.layers().enumerate() {
            for o in 1..=n_out {
                for i in 1..=n_in {
                    names.push(format!("{slot}.layer{}.weight[{o},{i}]", l + 1));
                }
            }
            for o in 1..=n_out {
                names.push(format!("{slot}.layer{}.bias[{o}]", l + 1));
            }
        }
        names
    }

    /// Backpropagation: a forward pass that keeps every layer's input and
    /// pre-activation, then one backward pass (the cost of about two
    /// evaluations, whatever the number of weights).
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        // Per layer, one after another: its input, its pre-activation `z`
        // and its output `σ(z)`.
        let (mut layer_in, mut pre, mut post) = (Units::new(), Units::new(), Units::new());
        let mut a = self.scaled_inputs(inputs);
        let mut start = 0;
        for (n_in, n_out, act) in self.layers() {
            layer_in.extend(a.iter().copied());
            let (w, b) = weights[start..start + n_out * n_in + n_out].split_at(n_out * n_in);
            let z: ArrayVec<f64, MAX_WIDTH> = (0..n_out)
                .map(|o| {
                    w[o * n_in..(o + 1) * n_in]
                        .iter()
                        .zip(&a)
                        .fold(b[o], |z, (wi, xi)| z + wi * xi)
                })
                .collect();
            a = z.iter().map(|&z| act.apply(z)).collect();
            pre.extend(z.iter().copied());
            post.extend(a.iter().copied());
            start += n_out * n_in + n_out;
        }
        let mut g: ArrayVec<f64, MAX_WIDTH> = match &self.output_scaling {
            Some(s) => outputs_bar
                .iter()
                .zip(&s.scale)
                .map(|(b, c)| b / c)
                .collect(),
            None => outputs_bar.iter().copied().collect(),
        };
        let (mut in_end, mut z_end, mut w_end) = (layer_in.len(), pre.len(), start);
        let layers: ArrayVec<_, MAX_LAYERS> = self.layers().collect();
        for &(n_in, n_out, act) in layers.iter().rev() {
            let w0 = w_end - (n_out * n_in + n_out);
            let a_in = &layer_in[in_end - n_in..in_end];
            let dz: ArrayVec<f64, MAX_WIDTH> = (0..n_out)
                .map(|o| g[o] * act.slope(pre[z_end - n_out + o], post[z_end - n_out + o]))
                .collect();
            for (o, &d) in dz.iter().enumerate() {
                for (wb, &x) in weights_bar[w0 + o * n_in..w0 + (o + 1) * n_in]
                    .iter_mut()
                    .zip(a_in)
                {
                    *wb += d * x;
                }
                weights_bar[w0 + n_out * n_in + o] += d;
            }
            g = (0..n_in)
                .map(|i| {
                    dz.iter()
                        .enumerate()
                        .map(|(o, &d)| weights[w0 + o * n_in + i] * d)
                        .sum()
                })
                .collect();
            (in_end, z_end, w_end) = (in_end - n_in, z_end - n_out, w0);
        }
        // `g` is now the adjoint of the (scaled) inputs.
        match &self.input_scaling {
            Some(s) => {
                for ((xb, gi), c) in inputs_bar.iter_mut().zip(&g).zip(&s.scale) {
                    *xb += gi * c;
                }
            }
            None => {
                for (xb, gi) in inputs_bar.iter_mut().zip(&g) {
                    *xb += gi;
                }
            }
        }
    }

    /// Glorot-uniform weights `U(−a, a)`, `a = √(6/(fan_in + fan_out))`, and
    /// zero biases (Flux's defaults), from the network's seed.
    fn initial_weights(&self) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(self.seed);
        let mut w = Vec::with_capacity(self.n_weights());
        for (n_in, n_out, _) in self.layers() {
            let a = (6.0 / (n_in + n_out) as f64).sqrt();
            w.extend((0..n_in * n_out).map(|_| rng.random_range(-a..a)));
            w.extend(std::iter::repeat_n(0.0, n_out));
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Activation::{Identity, Relu, Tanh};
    use num_dual::DualSVec64;

    fn paper_net() -> Mlp {
        Mlp::new(&[9, 10, 10, 2], &[Relu, Relu, Identity]).unwrap()
    }

    #[test]
    fn the_papers_network_has_232_weights_with_flux_names() {
        let net = paper_net();
        assert_eq!(net.n_weights(), 232);
        let names = net.weight_names("fxz");
        assert_eq!(names.len(), 232);
        assert_eq!(names[0], "fxz.layer1.weight[1,1]");
        assert_eq!(names[9 + 1], "fxz.layer1.weight[2,2]");
        assert_eq!(names[90], "fxz.layer1.bias[1]");
        assert_eq!(names[231], "fxz.layer3.bias[2]");
    }

    #[test]
    fn evaluates_w_x_plus_b_layer_by_layer() {
        // 2 → 2 (tanh) → 1 (identity), by hand.
        let net = Mlp::new(&[2, 2, 1], &[Tanh, Identity]).unwrap();
        let w = [0.5, -1.0, 2.0, 0.25, 0.1, -0.2, 3.0, -4.0, 0.7];
        let x = [0.3, -0.6];
        let h = [
            (0.5 * 0.3 - 1.0 * -0.6 + 0.1f64).tanh(),
            (2.0 * 0.3 + 0.25 * -0.6 - 0.2f64).tanh(),
        ];
        let mut y = [0.0];
        net.eval(&x, &w, &mut y);
        assert!((y[0] - (3.0 * h[0] - 4.0 * h[1] + 0.7)).abs() < 1e-15);
    }

    #[test]
    fn glorot_weights_are_seeded_bounded_and_biases_zero() {
        let net = paper_net().with_seed(7);
        let w = net.initial_weights();
        assert_eq!(w, paper_net().with_seed(7).initial_weights());
        assert_ne!(w, paper_net().with_seed(8).initial_weights());
        let a1 = (6.0f64 / 19.0).sqrt();
        assert!(w[..90].iter().all(|x| x.abs() < a1) && w[..90].iter().any(|x| x.abs() > 0.5 * a1));
        assert!(w[90..100].iter().all(|&b| b == 0.0));
    }

    #[test]
    fn weight_gradients_match_central_differences() {
        let net = Mlp::new(&[3, 4, 2], &[Tanh, Identity])
            .unwrap()
            .with_seed(3);
        let w = net.initial_weights();
        let x = [0.2, -0.5, 1.1];
        let n = w.len();
        assert_eq!(n, 3 * 4 + 4 + 4 * 2 + 2);
        for j in 0..n {
            let wd: Vec<DualSVec64<1>> = w
                .iter()
                .enumerate()
                .map(|(k, &v)| Scalar::with_partials(v, &[if k == j { 1.0 } else { 0.0 }]))
                .collect();
            let xd = x.map(DualSVec64::<1>::constant);
            let mut y = [DualSVec64::<1>::constant(0.0); 2];
            net.eval(&xd, &wd, &mut y);
            let f = |d: f64| {
                let mut wp = w.clone();
                wp[j] += d;
                let mut y = [0.0; 2];
                net.eval(&x, &wp, &mut y);
                y
            };
            let (p, m) = (f(1e-6), f(-1e-6));
            for o in 0..2 {
                let fd = (p[o] - m[o]) / 2e-6;
                assert!((y[o].partial(0) - fd).abs() < 1e-8, "w{j} out{o}");
            }
        }
    }

    #[test]
    fn backpropagation_is_the_forward_mode_vjp() {
        use Activation::{Sigmoid, Softplus};
        let net = Mlp::new(&[3, 5, 4, 2], &[Tanh, Sigmoid, Identity])
            .unwrap()
            .with_seed(5)
            .with_input_scaling(Scaling {
                offset: vec![1.0, -2.0, 0.5],
                scale: vec![0.5, 2.0, 1.5],
            })
            .unwrap()
            .with_output_scaling(Scaling {
                offset: vec![10.0, -3.0],
                scale: vec![0.1, 4.0],
            })
            .unwrap();
        let relu = Mlp::new(&[3, 6, 2], &[Relu, Softplus])
            .unwrap()
            .with_seed(9);
        let (x, y_bar) = ([0.7, -1.3, 2.2], [0.8, -1.9]);
        for net in [net, relu] {
            let w = net.initial_weights();
            // Both add to what is there.
            let (mut backprop, mut forward) = (vec![0.5; w.len()], vec![0.5; w.len()]);
            let (mut x_backprop, mut x_forward) = ([0.25; 3], [0.25; 3]);
            net.vjp(&x, &w, &y_bar, &mut x_backprop, &mut backprop);
            let eval = |x: &[_], w: &[_], y: &mut [_]| {
                net.eval(x, w, y);
                Ok::<(), std::convert::Infallible>(())
            };
            let Ok(()) = crate::autodiff::forward_vjp(
                (&x, &w),
                &y_bar,
                (&mut x_forward, &mut forward),
                eval,
            );
            assert!(backprop.iter().any(|&b| (b - 0.5).abs() > 1e-3));
            assert!(x_backprop.iter().all(|&b| (b - 0.25).abs() > 1e-6));
            let pairs = backprop
                .iter()
                .zip(&forward)
                .chain(x_backprop.iter().zip(&x_forward));
            for (j, (b, f)) in pairs.enumerate() {
                assert!(
                    (b - f).abs() < 1e-13 * (1.0 + f.abs()),
                    "entry {j}: {b} vs {f}"
                );
            }
        }
    }

    #[test]
    fn scalings_are_applied_and_checked() {
        let net = Mlp::new(&[1, 1], &[Identity]).unwrap();
        let scaled = net
            .clone()
            .with_input_scaling(Scaling {
                offset: vec![10.0],
                scale: vec![0.5],
            })
            .unwrap()
            .with_output_scaling(Scaling {
                offset: vec![100.0],
                scale: vec![0.01],
            })
            .unwrap();
        let mut y = [0.0];
        scaled.eval(&[14.0], &[3.0, 1.0], &mut y);
        // ((14 − 10)·0.5·3 + 1) / 0.01 + 100
        assert!((y[0] - 800.0).abs() < 1e-9);
        assert!(
            net.clone()
                .with_input_scaling(Scaling {
                    offset: vec![0.0; 2],
                    scale: vec![1.0; 2]
                })
                .is_err()
        );
        assert!(Mlp::new(&[9, 100, 2], &[Relu, Identity]).is_err());
        assert!(Mlp::new(&[2; 18], &[Tanh; 17]).is_err());
        assert!(Mlp::new(&[2; 17], &[Tanh; 16]).is_ok());
        assert!(Mlp::new(&[9, 10, 2], &[Relu]).is_err());
    }
}
