//! A network behind an input map stored with the parameters: the
//! prescaler the grey-box paper asks for (its §6), which keeps the
//! network's inputs of order one whatever their physical units.

use super::mlp::MAX_WIDTH;
use crate::Scalar;
use crate::slots::{Slot, Weights};
use arrayvec::ArrayVec;

/// The slot `N` seeing its inputs through `z = (x − offset) · scale`.
///
/// Unlike [`super::Scaling`] inside an [`super::Mlp`], the map is part of
/// the flat parameter vector: its `2·inputs` entries (`offset`, then
/// `scale`) come first among the slot's weights, named
/// `slot.prescaler.offset[i]` and `slot.prescaler.scale[i]`, saved and
/// loaded with the weights, set by
/// [`Simulation::set_prescaler`](crate::Simulation::set_prescaler) (e.g.
/// from [`crate::train::fit_prescaler`]) and left out of the trained
/// weights ([`Slot::fixed_weights`]). It starts as the identity.
#[derive(Debug, Clone, PartialEq)]
pub struct Prescaled<N>(pub N);

impl<N: Slot> Prescaled<N> {
    /// The number of the map's entries.
    fn map_len(&self) -> usize {
        2 * self.0.n_inputs()
    }
}

impl<N: Slot> Slot for Prescaled<N> {
    fn n_inputs(&self) -> usize {
        self.0.n_inputs()
    }
    fn n_outputs(&self) -> usize {
        self.0.n_outputs()
    }
    fn n_weights(&self) -> usize {
        self.map_len() + self.0.n_weights()
    }
    fn fixed_weights(&self) -> usize {
        self.map_len()
    }
    fn needs_physics(&self) -> bool {
        self.0.needs_physics()
    }
    #[inline]
    fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
        let n = inputs.len();
        let mut z = ArrayVec::<T, MAX_WIDTH>::new();
        z.extend(
            (inputs.iter().enumerate()).map(|(i, &x)| (x - weights.at(i)) * weights.at(n + i)),
        );
        self.0
            .eval(&z, weights.part(2 * n..weights.count()), outputs);
    }
    fn weight_names(&self, slot: &str) -> Vec<String> {
        let n = self.0.n_inputs();
        let map =
            |what: &'static str| (1..=n).map(move |i| format!("{slot}.prescaler.{what}[{i}]"));
        map("offset")
            .chain(map("scale"))
            .chain(self.0.weight_names(slot))
            .collect()
    }
    fn initial_weights(&self) -> Vec<f64> {
        let n = self.0.n_inputs();
        let mut w = vec![0.0; n];
        w.extend(std::iter::repeat_n(1.0, n));
        w.extend(self.0.initial_weights());
        w
    }
    /// The new map goes into the slot's first entries; the network behind
    /// it absorbs the change, so the slot's function of its inputs stays.
    fn remap_inputs(&self, weights: &mut [f64], offset: &[f64], scale: &[f64]) -> bool {
        let n = self.0.n_inputs();
        if offset.len() != n || scale.len() != n || weights.len() != self.n_weights() {
            return false;
        }
        let (map, inner) = weights.split_at_mut(2 * n);
        let (old_offset, old_scale) = map.split_at(n);
        if !self
            .0
            .absorb_input_map(inner, (old_offset, old_scale), (offset, scale))
        {
            return false;
        }
        map[..n].copy_from_slice(offset);
        map[n..].copy_from_slice(scale);
        true
    }
    fn vjp(
        &self,
        inputs: &[f64],
        weights: &[f64],
        outputs_bar: &[f64],
        inputs_bar: &mut [f64],
        weights_bar: &mut [f64],
    ) {
        let n = inputs.len();
        let (offset, rest) = weights.split_at(n);
        let (scale, inner) = rest.split_at(n);
        let z: ArrayVec<f64, MAX_WIDTH> =
            (0..n).map(|i| (inputs[i] - offset[i]) * scale[i]).collect();
        let mut z_bar: ArrayVec<f64, MAX_WIDTH> = std::iter::repeat_n(0.0, n).collect();
        let (map_bar, inner_bar) = weights_bar.split_at_mut(2 * n);
        self.0.vjp(&z, inner, outputs_bar, &mut z_bar, inner_bar);
        for i in 0..n {
            inputs_bar[i] += z_bar[i] * scale[i];
            map_bar[i] -= z_bar[i] * scale[i];
            map_bar[n + i] += z_bar[i] * (inputs[i] - offset[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ann::{Activation, Mlp, Scaling};

    fn net() -> Mlp {
        Mlp::new(&[3, 5, 2], &[Activation::Tanh, Activation::Identity])
            .unwrap()
            .with_seed(4)
    }

    #[test]
    fn it_is_the_network_with_the_same_input_scaling() {
        let scaling = Scaling {
            offset: vec![0.5, -2.0, 10.0],
            scale: vec![2.0, 0.25, 0.1],
        };
        let plain = net().with_input_scaling(scaling.clone()).unwrap();
        let pre = Prescaled(net());
        assert_eq!(pre.n_weights(), 6 + plain.n_weights());
        assert_eq!(pre.fixed_weights(), 6);
        let mut w: Vec<f64> = scaling
            .offset
            .iter()
            .chain(&scaling.scale)
            .copied()
            .collect();
        w.extend(plain.initial_weights());
        let x = [0.3, -1.0, 12.0];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        plain.eval(&x, &w[6..], &mut a);
        pre.eval(&x, &w[..], &mut b);
        for (a, b) in a.iter().zip(&b) {
            assert!((a - b).abs() <= 1e-15 * a.abs().max(1.0), "{a} vs {b}");
        }
        let names = pre.weight_names("f");
        assert_eq!(names[0], "f.prescaler.offset[1]");
        assert_eq!(names[5], "f.prescaler.scale[3]");
        assert_eq!(names[6], plain.weight_names("f")[0]);
        // The initial map is the identity.
        assert_eq!(&pre.initial_weights()[..6], &[0.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn a_new_input_map_keeps_the_function_of_the_inputs() {
        let scaling = Scaling {
            offset: vec![0.5, -2.0, 10.0],
            scale: vec![2.0, 0.25, 0.1],
        };
        // Through the network's own input scaling too.
        for net in [net(), net().with_input_scaling(scaling.clone()).unwrap()] {
            let pre = Prescaled(net.clone());
            let mut w = vec![0.4, -0.3, 1.5, 0.7, 2.0, 0.2];
            w.extend(net.initial_weights());
            let before = w.clone();
            assert!(pre.remap_inputs(&mut w, &[1.0, 2.0, -3.0], &[0.5, 4.0, 0.05]));
            assert_eq!(&w[..6], &[1.0, 2.0, -3.0, 0.5, 4.0, 0.05]);
            for x in [[0.3, -1.0, 12.0], [2.0, 0.0, -4.0]] {
                let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
                pre.eval(&x, &before[..], &mut a);
                pre.eval(&x, &w[..], &mut b);
                for (a, b) in a.iter().zip(&b) {
                    assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
                }
            }
            // A zero scale cannot be absorbed, and changes nothing.
            let kept = w.clone();
            assert!(!pre.remap_inputs(&mut w, &[0.0; 3], &[1.0, 0.0, 1.0]));
            assert_eq!(w, kept);
        }
    }

    #[test]
    fn its_vjp_matches_forward_mode_in_inputs_and_every_weight() {
        let pre = Prescaled(net());
        let mut w = vec![0.4, -0.3, 1.5, 0.7, 2.0, 0.2];
        w.extend(net().initial_weights());
        let x = [0.3, -1.0, 2.0];
        let y_bar = [0.8, -1.3];
        let (mut xb, mut wb) = (vec![0.0; 3], vec![0.0; w.len()]);
        pre.vjp(&x, &w, &y_bar, &mut xb, &mut wb);
        // Forward mode: the default VJP of the trait, through `eval`.
        struct Forward<'a>(&'a Prescaled<Mlp>);
        impl Slot for Forward<'_> {
            fn n_inputs(&self) -> usize {
                self.0.n_inputs()
            }
            fn n_outputs(&self) -> usize {
                self.0.n_outputs()
            }
            fn n_weights(&self) -> usize {
                self.0.n_weights()
            }
            fn needs_physics(&self) -> bool {
                false
            }
            fn eval<T: Scalar, W: Weights<T>>(&self, inputs: &[T], weights: W, outputs: &mut [T]) {
                self.0.eval(inputs, weights, outputs)
            }
        }
        let (mut xf, mut wf) = (vec![0.0; 3], vec![0.0; w.len()]);
        Forward(&pre).vjp(&x, &w, &y_bar, &mut xf, &mut wf);
        for (a, b) in xb.iter().chain(&wb).zip(xf.iter().chain(&wf)) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
