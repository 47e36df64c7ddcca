//! One evaluation of the design model at a trial point (module docs of [`super`], steps 1-4):
//! every quantity with its derivative along every variable, and the coil fills.

use super::{moved_input, moves_nodes, refuse, CoilFill, DesignModel};
use crate::design::chain::{self, Point, Quantity, Values};
use crate::design::input::DesignInput;
use crate::design::optimize::Refused;
use crate::design::shape::{Effect, ParamKind};
use crate::design::size;

/// Every quantity at a point with its derivatives.
#[derive(Debug, Clone)]
pub struct QuantitiesAt {
    /// Values ([`chain::QUANTITIES`] order).
    pub values: Values,
    /// Per variable: the derivatives of every quantity.
    pub grads: Vec<Values>,
    /// Per coil fill constraint: g and dg/dv.
    pub fill: Vec<(f64, Vec<f64>)>,
    /// The magnetic force, N.
    pub force_n: f64,
    /// The moved design input.
    pub input: DesignInput,
}

impl DesignModel<'_> {
    /// Evaluates the design at variable values `v`: every quantity and its gradient with
    /// respect to the variables (per unit of each), and the coil fill (value, gradient).
    pub fn quantities(&mut self, v: &[f64]) -> Result<QuantitiesAt, Refused> {
        if let Some((lv, q)) = &self.last {
            if lv.as_slice() == v {
                return Ok(q.clone());
            }
        }
        let q = self.compute(v)?;
        self.last = Some((v.to_vec(), q.clone()));
        Ok(q)
    }

    fn compute(&mut self, v: &[f64]) -> Result<QuantitiesAt, Refused> {
        let xs = self.set_point(v);
        let geom = self.set.check(&xs).map_err(refuse)?;
        let input = moved_input(&self.start, &self.vars, v).map_err(refuse)?;
        let morph = self.moved_morph(v)?;
        let (gap, rest) = chain::reading_gap(&input);
        let mesh = morph.at_gap(gap).map_err(refuse)?;
        for var in &self.vars {
            for &k in &var.shape {
                if let Effect::Turns { coil } = self.set.effects[k] {
                    self.engine.model.coils[coil].turns = xs[k];
                }
            }
        }
        let i_c = input.mechanics.drive.contact_current_a;
        let mag = chain::magnetic_point(
            &self.engine,
            &mesh,
            &self.set,
            i_c,
            self.warm.as_deref(),
            &mut self.solver,
            rest,
        )
        .map_err(refuse)?;
        self.warm = Some(mag.a_phi.clone());
        let point = Point::new(&input, mag.force_n, mag.force_bound_n).map_err(refuse)?;
        let sizes = size::size_derivatives_at(&geom, &self.set)
            .ok_or_else(|| Refused("a region changed its number of vertices".into()))?;
        let mut values = point.values;
        let mut grads: Vec<Values> = Vec::with_capacity(self.vars.len());
        let sens = mag
            .sensitivity
            .as_ref()
            .ok_or_else(|| Refused("no sensitivities".into()))?;
        for i in 0..self.vars.len() {
            grads.push(self.gradient_along(i, v, (&mag, sens, rest), &sizes, &point)?);
        }
        let iq = Quantity::OperatingTime.index();
        if let Some(m) = &self.op_model {
            values[iq] = m.at(v);
            for (g, d) in grads.iter_mut().zip(&m.gradient) {
                g[iq] = *d;
            }
        }
        let fill = self
            .fill
            .iter()
            .map(|f| self.fill_value(f, &geom))
            .collect();
        Ok(QuantitiesAt {
            values,
            grads,
            fill,
            force_n: mag.force_n,
            input,
        })
    }

    /// Every quantity's derivative along variable `i` at `v`: the force's from the
    /// magnetic point `mag` (its sensitivities `sens`: the nodes moved along the variable's
    /// own field, the rest from the set; the current; the clearance when the force is read
    /// away from the rest gap, `rest` false), the sizes' from `sizes`, the mechanics' from
    /// `point`.
    fn gradient_along(
        &self,
        i: usize,
        v: &[f64],
        (mag, sens, rest): (
            &chain::MagneticPoint,
            &crate::fem::sensitivity::MagneticSensitivity,
            bool,
        ),
        sizes: &[size::Size],
        point: &Point,
    ) -> Result<Values, Refused> {
        let var = &self.vars[i];
        // the node motion along the variable's own field, the rest (gap, turns) by the set
        let mut d_force: f64 = match &self.node_velocity[i] {
            Some((vel, _)) => sens.along(vel, None).map_err(refuse)?.force_n,
            None => 0.0,
        };
        d_force += var
            .shape
            .iter()
            .filter(|&&k| !moves_nodes(&self.set, k))
            .map(|&k| mag.d_force[k])
            .sum::<f64>();
        if var.current {
            d_force += mag.d_force_d_current;
        }
        if !rest && var.paths.iter().any(|p| p == "contact.clearance_um") {
            d_force -= mag.d_force_d_gap_um;
        }
        let mut d_size = size::Size::ZERO;
        for &k in &var.shape {
            d_size.actuator_height_mm += sizes[k].actuator_height_mm;
            d_size.actuator_outer_diameter_mm += sizes[k].actuator_outer_diameter_mm;
            d_size.magnet_volume_mm3 += sizes[k].magnet_volume_mm3;
            d_size.coil_fill_factor += sizes[k].coil_fill_factor;
        }
        let dm = point
            .mechanics_partial(&var.paths, v[i])
            .map_err(|e| Refused(format!("mechanics partial of {}: {e}", var.paths[0])))?;
        Ok(point.derivative(d_force, dm, d_size))
    }

    /// The coil fill N d^2 / A - 1 <= 0 as g = 1 - N d^2 / A >= 0, and dg/dv_i.
    fn fill_value(&self, f: &CoilFill, geom: &crate::geometry::Geometry) -> (f64, Vec<f64>) {
        let (area, rates) = size::region_area(geom, &self.set, f.region);
        let turns = geom.regions[f.region]
            .coil
            .as_ref()
            .map_or(0.0, |c| c.turns);
        let turns_k = self.set.params.iter().position(|p| {
            p.kind == ParamKind::Turns && p.paths[0] == format!("region.{}.coil.turns", f.name)
        });
        let need = turns * f.wire_mm * f.wire_mm;
        let g = 1.0 - need / area;
        let grad = self
            .vars
            .iter()
            .map(|var| {
                let da: f64 = var.shape.iter().map(|&k| rates[k]).sum();
                let dn: f64 = var.shape.iter().filter(|&&k| Some(k) == turns_k).count() as f64;
                need / (area * area) * da - dn * f.wire_mm * f.wire_mm / area
            })
            .collect();
        (g, grad)
    }

    /// The objective's value and gradient (physical) from the quantities.
    pub(super) fn objective_of(&self, q: &QuantitiesAt) -> (f64, Vec<f64>) {
        let (obj, max) = self.objective;
        let s = if max { -1.0 } else { 1.0 };
        let i = obj.index();
        (s * q.values[i], q.grads.iter().map(|g| s * g[i]).collect())
    }
}
