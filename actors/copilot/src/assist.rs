//! One copilot tick from observation to the velocity that moves the cursor: the copilot's actions, the
//! charges, the field's velocity and the blend. The same path serves the actor, the training environment
//! and the offline evaluation, so what is evaluated is what runs.

use crate::blend::Blend;
use crate::candidates::Vec2;
use crate::charge::ChargeConfig;
use crate::copilot::{Copilot, CopilotError, Observation};

/// What one tick produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Assisted {
    /// The copilot's actions, one per goal (empty without a copilot).
    pub actions: Vec<f64>,
    /// The charges on the goals (empty without a copilot).
    pub charges: Vec<f64>,
    /// The field's velocity v_CP (a.u./s).
    pub field_velocity: Vec2,
    /// The velocity to apply (a.u./s): the blend, or the decoded velocity without a copilot.
    pub velocity: Vec2,
}

/// A copilot (or none) with its goals, field and blend.
pub struct Assist {
    copilot: Option<Box<dyn Copilot>>,
    goals: Vec<Vec2>,
    charge: ChargeConfig,
    blend: Blend,
    dt: f64,
}

impl std::fmt::Debug for Assist {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Assist")
            .field("copilot", &self.name())
            .field("goals", &self.goals)
            .field("charge", &self.charge)
            .field("blend", &self.blend)
            .field("dt", &self.dt)
            .finish()
    }
}

impl Assist {
    /// `copilot` (or none: the decoded velocity passes unchanged) scoring `goals`, for ticks of `dt` s.
    /// Errors when the copilot's actions do not match the goals.
    pub fn new(
        copilot: Option<Box<dyn Copilot>>,
        goals: Vec<Vec2>,
        charge: ChargeConfig,
        blend: Blend,
        dt: f64,
    ) -> Result<Assist, CopilotError> {
        if let Some(c) = &copilot
            && c.n_actions() != goals.len()
        {
            return Err(CopilotError::Model(format!(
                "{} gives {} actions for {} candidate goals",
                c.name(),
                c.n_actions(),
                goals.len()
            )));
        }
        Ok(Assist {
            copilot,
            goals,
            charge,
            blend,
            dt,
        })
    }

    /// The copilot's name (`none` without one).
    pub fn name(&self) -> String {
        self.copilot.as_ref().map_or("none".into(), |c| c.name())
    }

    /// The candidate goals, in action order.
    pub fn goals(&self) -> &[Vec2] {
        &self.goals
    }

    /// A trial starts: the copilot forgets.
    pub fn reset(&mut self) {
        if let Some(c) = self.copilot.as_mut() {
            c.reset();
        }
    }

    /// One tick.
    pub fn step(&mut self, obs: Observation) -> Result<Assisted, CopilotError> {
        let Some(copilot) = self.copilot.as_mut() else {
            return Ok(Assisted {
                actions: Vec::new(),
                charges: Vec::new(),
                field_velocity: [0.0, 0.0],
                velocity: obs.decoded,
            });
        };
        let actions = copilot.act(obs)?;
        from_actions(
            actions,
            &self.goals,
            &self.charge,
            &self.blend,
            obs,
            self.dt,
        )
    }
}

/// `actions` (one per goal) through the charge field and the blend: the part of a tick after the copilot
/// (the training environment calls it with the policy's actions).
pub fn from_actions(
    actions: Vec<f64>,
    goals: &[Vec2],
    charge: &ChargeConfig,
    blend: &Blend,
    obs: Observation,
    dt: f64,
) -> Result<Assisted, CopilotError> {
    if actions.len() != goals.len() {
        return Err(CopilotError::Output(format!(
            "{} actions for {} goals",
            actions.len(),
            goals.len()
        )));
    }
    let charges = charge.charges(&actions);
    let v_cp = charge.velocity(&charges, goals, obs.cursor);
    let velocity = blend.apply(obs.decoded, v_cp, dt);
    Ok(Assisted {
        actions,
        charges,
        field_velocity: v_cp,
        velocity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bayes::{BayesConfig, BayesCopilot};
    use crate::candidates::center_out;

    #[test]
    fn without_a_copilot_the_decoded_velocity_passes() {
        let mut a = Assist::new(
            None,
            center_out(0.7),
            ChargeConfig::default(),
            Blend::default(),
            0.05,
        )
        .unwrap();
        let out = a
            .step(Observation {
                cursor: [0.1, 0.2],
                decoded: [0.3, -0.4],
            })
            .unwrap();
        assert_eq!(out.velocity, [0.3, -0.4]);
        assert!(out.charges.is_empty());
    }

    #[test]
    fn the_bayes_copilot_pulls_toward_where_the_user_heads() {
        let goals = center_out(0.7);
        let bayes = BayesCopilot::new(BayesConfig::default(), goals.clone());
        let mut a = Assist::new(
            Some(Box::new(bayes)),
            goals.clone(),
            ChargeConfig::default(),
            Blend::default(),
            0.05,
        )
        .unwrap();
        let mut out = None;
        for _ in 0..8 {
            out = Some(
                a.step(Observation {
                    cursor: [0.2, 0.0],
                    decoded: [0.5, 0.0],
                })
                .unwrap(),
            );
        }
        let out = out.unwrap();
        // goal 8 is (0.7, 0): the field points along +x and the blend is faster than 0.6 x decoded
        assert!(
            out.field_velocity[0] > 0.5 && out.field_velocity[1].abs() < 0.05,
            "{out:?}"
        );
        assert!(out.velocity[0] > 0.3, "{out:?}");
    }

    #[test]
    fn a_copilot_with_the_wrong_number_of_actions_is_refused() {
        let bayes = BayesCopilot::new(BayesConfig::default(), center_out(0.7)[..4].to_vec());
        let e = Assist::new(
            Some(Box::new(bayes)),
            center_out(0.7),
            ChargeConfig::default(),
            Blend::default(),
            0.05,
        )
        .unwrap_err();
        assert!(e.to_string().contains("4 actions for 9"), "{e}");
    }
}
