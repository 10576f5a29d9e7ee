//! The run log: a struct-of-arrays record of every logged quantity, one flat row-major `Vec<f64>` per
//! column. The simulator reserves room for the rows of the mission's own time limit (address space only: a
//! page is touched when its rows are written), so a run that ends within it never moves a column; a longer
//! explicit time limit is not reserved, the columns grow by amortised doubling beyond it.

macro_rules! log_struct {
    ($( $(#[$doc:meta])* $name:ident : $width:expr ),* $(,)?) => {
        /// Struct-of-arrays log of a run: each column is a flat, row-major `Vec<f64>` of `n * width`
        /// values (see [`Log::columns`] for the names and widths).
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct Log {
            /// Number of rows.
            pub n: usize,
            $( $(#[$doc])* pub $name: Vec<f64>, )*
        }

        impl Log {
            /// `(name, width)` of every column, in order.
            pub const COLUMNS: &'static [(&'static str, usize)] = &[$( (stringify!($name), $width) ),*];

            /// `(name, width)` of every column, in order.
            pub fn columns() -> &'static [(&'static str, usize)] {
                Self::COLUMNS
            }

            /// An empty log with room for `rows` rows.
            pub fn with_capacity(rows: usize) -> Self {
                Self { n: 0, $( $name: Vec::with_capacity(rows * $width), )* }
            }

            /// Whether every column holds its `n * width` values (a log built by the simulator does).
            pub fn is_complete(&self) -> bool {
                true $( && self.$name.len() == self.n * $width )*
            }

            /// A copy with every column at its `n * width` values: cut where it is longer, padded with NaN
            /// where it is shorter (for reading a hand-made, inconsistent log without panicking).
            #[must_use]
            pub fn padded(&self) -> Self {
                let pad = |c: &[f64], len: usize| {
                    let mut v: Vec<f64> = c.iter().copied().take(len).collect();
                    v.resize(len, f64::NAN);
                    v
                };
                Self { n: self.n, $( $name: pad(&self.$name, self.n * $width), )* }
            }

            /// The column `name` as a flat slice, if it exists.
            pub fn column(&self, name: &str) -> Option<&[f64]> {
                match name {
                    $( stringify!($name) => Some(&self.$name), )*
                    _ => None,
                }
            }

            /// Moves every column out, as `(name, width, data)`.
            pub fn into_columns(self) -> Vec<(&'static str, usize, Vec<f64>)> {
                vec![$( (stringify!($name), $width, self.$name) ),*]
            }
        }

        /// The columns of a [`LogBlock`] that hold `+0.0` in every row (a quantity the run does not have: no
        /// tether, no disturbance, still water): their rows are not gathered, the block's rows of them stay
        /// `+0.0` and are appended as they are ([`LogBlock::set_zeros`]).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct LogZeros {
            $( $(#[$doc])* pub $name: bool, )*
        }

        /// Rows of a [`Log`] gathered column by column in fixed arrays and appended to the log
        /// [`LogBlock::ROWS`] at a time ([`LogBlock::append_to`]): one capacity check and one copy per column
        /// and block instead of one per column and row.
        #[derive(Clone, Debug)]
        pub struct LogBlock {
            /// Rows gathered, at most [`LogBlock::ROWS`].
            n: usize,
            /// The columns whose rows stay `+0.0` and are not gathered (none unless set).
            zeros: LogZeros,
            $( $(#[$doc])* pub $name: [[f64; $width]; LOG_BLOCK_ROWS], )*
        }

        impl LogBlock {
            /// Rows a block holds.
            pub const ROWS: usize = LOG_BLOCK_ROWS;

            /// An empty block, on the heap (it holds `ROWS` rows of every column).
            pub fn boxed() -> Box<Self> {
                Box::new(Self { n: 0, zeros: LogZeros::default(), $( $name: [[0.0; $width]; LOG_BLOCK_ROWS], )* })
            }

            /// The index of a new row to fill in every column (the block's rows are appended to `log` first
            /// when it is full).
            #[inline]
            pub fn next_row(&mut self, log: &mut Log) -> usize {
                if self.n >= LOG_BLOCK_ROWS {
                    self.append_to(log);
                }
                // Below ROWS (a power of two) here: the mask only tells the compiler so.
                let k = self.n & (LOG_BLOCK_ROWS - 1);
                self.n = k + 1;
                k
            }

            /// The columns whose rows are not gathered ([`LogBlock::set_zeros`]).
            #[inline]
            pub fn zeros(&self) -> LogZeros {
                self.zeros
            }

            /// Marks the columns of `zeros` as holding `+0.0` in every row: their rows in the block are set
            /// to `+0.0` and stay so (whoever fills the rows leaves them alone), and are appended as such.
            pub fn set_zeros(&mut self, zeros: LogZeros) {
                $( if zeros.$name {
                    self.$name = [[0.0; $width]; LOG_BLOCK_ROWS];
                } )*
                self.zeros = zeros;
            }

            /// Appends the rows gathered to `log`, in order, and empties the block.
            pub fn append_to(&mut self, log: &mut Log) {
                let n = self.n.min(LOG_BLOCK_ROWS);
                $( if let Some(rows) = self.$name.get(..n) {
                    log.$name.extend_from_slice(rows.as_flattened());
                } )*
                log.n += n;
                self.n = 0;
            }

            /// Row `k` of every column, to fill in (`None` beyond [`LogBlock::ROWS`]).
            #[inline]
            pub fn row_mut(&mut self, k: usize) -> Option<LogRowMut<'_>> {
                Some(LogRowMut { $( $name: self.$name.get_mut(k)?, )* })
            }
        }

        /// One row of a [`LogBlock`], every column's slot (see [`Log::columns`]).
        #[derive(Debug)]
        pub struct LogRowMut<'a> {
            $( $(#[$doc])* pub $name: &'a mut [f64; $width], )*
        }
    };
}

/// Rows of a [`LogBlock`] (a power of two).
const LOG_BLOCK_ROWS: usize = 64;

log_struct! {
    /// Time [s].
    t: 1,
    /// Position and Euler angles `[x, y, z, phi, theta, psi]` (NED, m and rad).
    eta: 6,
    /// Body velocities `[u, v, w, p, q, r]`.
    nu: 6,
    /// References `[u_r, w_r, r_r]` from the guidance.
    x_r: 3,
    /// Their derivatives (filtered, reset at switches).
    x_r_dot: 3,
    /// Desired heading `psi_d` (eq 16).
    psi_d: 1,
    /// Path tangent `psi_p`.
    psi_p: 1,
    /// Along-track error `x_e` (eq 8).
    x_e: 1,
    /// Cross-track error `y_e` (eq 8).
    y_e: 1,
    /// Vertical error `z_e` (eq 8).
    z_e: 1,
    /// Heading error `psi_e = ssa(psi - psi_d)`.
    psi_e: 1,
    /// Horizontal path coordinate of the vehicle's projection [m].
    s: 1,
    /// Active segment index.
    segment: 1,
    /// Commanded `[X, Z, N]` from the controller.
    tau_cmd: 3,
    /// `[X, Z, N]` the thrusters actually deliver to the plant.
    tau_achieved: 3,
    /// Shaft speeds [rpm].
    rpm: 6,
    /// Commanded shaft speeds [rpm].
    rpm_cmd: 6,
    /// Thrusts [N].
    thrust: 6,
    /// Frobenius norm of the RBF weights `||W_hat||`.
    w_norm: 1,
    /// Disturbance-observer gains `D_hat` (eq 34).
    d_hat: 3,
    /// Network plus observer estimate `Delta_hat + D_hat ⊙ tanh(E_x / eps)`.
    estimate: 3,
    /// State-estimator output `X_hat` (eq 30).
    x_hat: 3,
    /// The true external disturbance `[X, Y, Z, K, M, N]` acting on the plant, body axes [N, N m].
    tau_dist: 6,
    /// The same as the accelerations it causes in `[u, w, r]` (`X/M_11, Z/M_33, N/M_66`), beside the
    /// controller's `estimate` [m/s², m/s², rad/s²].
    d_true: 3,
    /// 1 when a thruster is at its limit (allocation), else 0.
    saturated: 1,
    /// Total shaft power [W].
    power: 1,
    /// 1 for each thruster the autopilot considers healthy, 0 once it has detected its failure.
    thruster_ok: 6,
    /// 1 while the fail-safe holds every thruster stopped, else 0.
    failsafe: 1,
    /// Fraction of the hull height above the water (0 submerged; see `model::surface`).
    emerged: 1,
    /// The navigation filter's `eta_hat` (the truth with `[scenario.sensors] suite = "ideal"`).
    eta_nav: 6,
    /// The navigation filter's `nu_hat` (the truth with `suite = "ideal"`).
    nu_nav: 6,
    /// Velocity of the current at the vehicle, NED [m/s] (constant plus Gauss–Markov, at its depth).
    current: 3,
    /// Velocity of the wave particles at the vehicle, NED [m/s].
    wave_velocity: 3,
    /// Force of the tether on the vehicle at its attachment point, NED [N] (zero without a tether).
    tether_force: 3,
    /// The tether's wrench on the vehicle `[X, Y, Z, K, M, N]`, body axes about the body origin [N, N m]
    /// (part of `tau_dist`).
    tether_tau: 6,
    /// The tether's wrench as the accelerations it alone causes in `[u, w, r]` (`X/M_11, Z/M_33, N/M_66`),
    /// beside the controller's `estimate` [m/s², m/s², rad/s²] (part of `d_true`).
    d_tether: 3,
}
