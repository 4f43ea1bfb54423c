//! The Kalman filter's state vector (SPEC section 4): [p_x, p_y, v+x, v-x, v+y, v-y, 1].

/// Length of the state.
pub const STATE_DIM: usize = 7;
/// Indices of the positions.
pub const POSITION: [usize; 2] = [0, 1];
/// Index of v+x (right).
pub const RIGHT: usize = 2;
/// Index of v-x (left).
pub const LEFT: usize = 3;
/// Index of v+y (up).
pub const UP: usize = 4;
/// Index of v-y (down).
pub const DOWN: usize = 5;
/// Indices of the four velocity entries.
pub const VELOCITY: [usize; 4] = [RIGHT, LEFT, UP, DOWN];
/// Index of the constant 1.
pub const CONSTANT: usize = 6;

/// One of the four discrete actions the decoder knows, in the order of the CNN's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// Left hand (or left leg): cursor left.
    Left,
    /// Right hand (or right leg): cursor right.
    Right,
    /// Both hands (or both legs): cursor up.
    Up,
    /// Feet (or still): cursor down.
    Down,
}

impl Action {
    /// The four actions in the CNN's output order.
    pub const ALL: [Action; 4] = [Action::Left, Action::Right, Action::Up, Action::Down];

    /// The state index of this action's velocity entry.
    pub fn state_index(self) -> usize {
        match self {
            Action::Left => LEFT,
            Action::Right => RIGHT,
            Action::Up => UP,
            Action::Down => DOWN,
        }
    }

    /// Index in the CNN's output order.
    pub fn output_index(self) -> usize {
        Action::ALL.iter().position(|a| *a == self).unwrap()
    }

    /// Action for a CNN output index.
    pub fn from_output_index(i: usize) -> Option<Action> {
        Action::ALL.get(i).copied()
    }
}
