//! The run log: a struct-of-arrays record of every logged quantity, one flat row-major `Vec<f64>` per
//! column. The simulator reserves room for the rows of the mission's own time limit (address space only: a
//! page is touched when its rows are written), so a run that ends within it never moves a column; a longer
//! explicit time limit is not reserved, the columns grow by amortised doubling beyond it. The columns a run
//! knows in advance (zeros for a quantity it does not have, the navigation's when it flies on the truth)
//! are not stored at all: a Case 1 log is 9.4 MB instead of 14.5 MB.

use std::borrow::Cow;

macro_rules! log_struct {
    ($( $(#[$doc:meta])* $name:ident : $width:expr ),* $(,)?) => {
        /// Struct-of-arrays log of a run: each column is a flat, row-major `Vec<f64>` of `n * width`
        /// values (see [`Log::columns`] for the names and widths).
        ///
        /// A column the run knows in advance is not stored: one that holds `+0.0` in every row
        /// ([`Log::zeros`]: the tether's columns without a tether, the current's in still water, ...), and
        /// the navigation filter's `eta_nav` and `nu_nav` when they are the truth's `eta` and `nu` in every
        /// row ([`Log::nav_is_truth`]: a run on the true state). Such a column's `Vec` is empty;
        /// [`Log::column`], [`Log::into_columns`], [`Log::store_all`] and [`Log::padded`] give its values,
        /// [`Log::into_stored_columns`] what it holds without building it.
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct Log {
            /// Number of rows.
            pub n: usize,
            /// The columns that hold `+0.0` in every row and are not stored (their `Vec` empty).
            pub zeros: LogColumnSet,
            /// Whether `eta_nav` and `nu_nav` are `eta` and `nu` in every row and not stored (their `Vec`
            /// empty).
            pub nav_is_truth: bool,
            $( $(#[$doc])* pub $name: Vec<f64>, )*
        }

        impl Log {
            /// `(name, width)` of every column, in order.
            pub const COLUMNS: &'static [(&'static str, usize)] = &[$( (stringify!($name), $width) ),*];

            /// `(name, width)` of every column, in order.
            pub fn columns() -> &'static [(&'static str, usize)] {
                Self::COLUMNS
            }

            /// An empty log with room for `rows` rows, every column stored.
            pub fn with_capacity(rows: usize) -> Self {
                Self::with_unstored(rows, LogColumnSet::default(), false)
            }

            /// An empty log with room for `rows` rows of the columns it stores: not those of `zeros`
            /// ([`Log::zeros`]), nor the navigation columns if `nav_is_truth` ([`Log::nav_is_truth`]).
            pub fn with_unstored(rows: usize, zeros: LogColumnSet, nav_is_truth: bool) -> Self {
                let mut log = Self { n: 0, zeros, nav_is_truth, ..Self::default() };
                let unstored = log.unstored();
                $( if !unstored.$name {
                    log.$name = Vec::with_capacity(rows * $width);
                } )*
                log
            }

            /// The columns this log does not store: [`Log::zeros`], and `eta_nav` and `nu_nav` if
            /// [`Log::nav_is_truth`].
            pub fn unstored(&self) -> LogColumnSet {
                let mut set = self.zeros;
                set.eta_nav |= self.nav_is_truth;
                set.nu_nav |= self.nav_is_truth;
                set
            }

            /// Whether every stored column holds its `n * width` values and every column not stored is empty
            /// (a log built by the simulator does).
            pub fn is_complete(&self) -> bool {
                let unstored = self.unstored();
                true $( && self.$name.len() == if unstored.$name { 0 } else { self.n * $width } )*
            }

            /// Stores every column: those of [`Log::zeros`] as `n * width` zeros, the navigation columns of
            /// a log whose [`Log::nav_is_truth`] as copies of `eta` and `nu`.
            pub fn store_all(&mut self) {
                $( if self.zeros.$name {
                    self.$name = vec![0.0; self.n * $width];
                } )*
                self.zeros = LogColumnSet::default();
                if self.nav_is_truth {
                    self.eta_nav = self.eta.clone();
                    self.nu_nav = self.nu.clone();
                    self.nav_is_truth = false;
                }
            }

            /// A copy with every column stored ([`Log::store_all`]) at its `n * width` values: cut where it
            /// is longer, padded with NaN where it is shorter (for reading a hand-made, inconsistent log
            /// without panicking).
            #[must_use]
            pub fn padded(&self) -> Self {
                let mut full = self.clone();
                full.store_all();
                let pad = |c: &[f64], len: usize| {
                    let mut v: Vec<f64> = c.iter().copied().take(len).collect();
                    v.resize(len, f64::NAN);
                    v
                };
                Self {
                    n: full.n,
                    zeros: LogColumnSet::default(),
                    nav_is_truth: false,
                    $( $name: pad(&full.$name, full.n * $width), )*
                }
            }

            /// The values of the column `name` as a flat slice, if it exists (built for a column not
            /// stored, borrowed otherwise).
            pub fn column(&self, name: &str) -> Option<Cow<'_, [f64]>> {
                match name {
                    "eta_nav" if self.nav_is_truth => Some(Cow::Borrowed(&self.eta)),
                    "nu_nav" if self.nav_is_truth => Some(Cow::Borrowed(&self.nu)),
                    $( stringify!($name) => Some(if self.zeros.$name {
                        Cow::Owned(vec![0.0; self.n * $width])
                    } else {
                        Cow::Borrowed(&self.$name)
                    }), )*
                    _ => None,
                }
            }

            /// Moves every column out, as `(name, width, data)`, every one stored first
            /// ([`Log::store_all`]).
            pub fn into_columns(mut self) -> Vec<(&'static str, usize, Vec<f64>)> {
                self.store_all();
                vec![$( (stringify!($name), $width, self.$name) ),*]
            }

            /// Moves every column out as it is, `(name, width, column)`: its values, or what a column not
            /// stored holds ([`LogColumn`]), without building it.
            pub fn into_stored_columns(self) -> Vec<(&'static str, usize, LogColumn)> {
                let unstored = self.unstored();
                let truth = |name: &str| if name == "eta_nav" { "eta" } else { "nu" };
                vec![$( (
                    stringify!($name),
                    $width,
                    if self.zeros.$name {
                        LogColumn::Zeros
                    } else if unstored.$name {
                        LogColumn::SameAs(truth(stringify!($name)))
                    } else {
                        LogColumn::Values(self.$name)
                    },
                ) ),*]
            }
        }

        /// One flag for each column of a [`Log`] (a set of its columns).
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct LogColumnSet {
            $( $(#[$doc])* pub $name: bool, )*
        }

        /// Rows of a [`Log`] gathered column by column in fixed arrays and appended to the log
        /// [`LogBlock::ROWS`] at a time ([`LogBlock::append_to`]): one capacity check and one copy per column
        /// and block instead of one per column and row.
        #[derive(Clone, Debug)]
        pub struct LogBlock {
            /// Rows gathered, at most [`LogBlock::ROWS`].
            n: usize,
            /// The columns neither gathered nor appended (none unless set).
            skip: LogColumnSet,
            $( $(#[$doc])* pub $name: [[f64; $width]; LOG_BLOCK_ROWS], )*
        }

        impl LogBlock {
            /// Rows a block holds.
            pub const ROWS: usize = LOG_BLOCK_ROWS;

            /// An empty block, on the heap (it holds `ROWS` rows of every column).
            pub fn boxed() -> Box<Self> {
                Box::new(Self { n: 0, skip: LogColumnSet::default(), $( $name: [[0.0; $width]; LOG_BLOCK_ROWS], )* })
            }

            /// The index of a new row to fill in every column, `None` when the block is full (its rows are
            /// to be taken first: [`LogBlock::append_to`]).
            #[inline]
            pub fn push_row(&mut self) -> Option<usize> {
                let k = self.n;
                if k >= LOG_BLOCK_ROWS {
                    return None;
                }
                self.n = k + 1;
                Some(k)
            }

            /// Rows gathered, at most [`LogBlock::ROWS`].
            #[inline]
            pub fn len(&self) -> usize {
                self.n.min(LOG_BLOCK_ROWS)
            }

            /// Empties the block (its rows dropped).
            #[inline]
            pub fn clear(&mut self) {
                self.n = 0;
            }

            /// Whether no row is gathered.
            #[inline]
            pub fn is_empty(&self) -> bool {
                self.n == 0
            }

            /// The columns that are neither gathered nor appended ([`LogBlock::set_skip`]).
            #[inline]
            pub fn skip(&self) -> LogColumnSet {
                self.skip
            }

            /// Marks the columns of `skip` as not gathered (whoever fills the rows leaves them alone) and not
            /// appended: those a log does not store ([`Log::unstored`]).
            pub fn set_skip(&mut self, skip: LogColumnSet) {
                self.skip = skip;
            }

            /// Appends the rows gathered to `log`, in order, and empties the block (the columns of
            /// [`LogBlock::skip`] left out).
            pub fn append_to(&mut self, log: &mut Log) {
                let n = self.n.min(LOG_BLOCK_ROWS);
                $( if let (false, Some(rows)) = (self.skip.$name, self.$name.get(..n)) {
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

/// A column as [`Log::into_stored_columns`] gives it.
#[derive(Clone, Debug, PartialEq)]
pub enum LogColumn {
    /// Its `n * width` values.
    Values(Vec<f64>),
    /// `n * width` zeros, not stored ([`Log::zeros`]).
    Zeros,
    /// The values of the column named, not stored ([`Log::nav_is_truth`]: `"eta"` for `eta_nav`, `"nu"` for
    /// `nu_nav`).
    SameAs(&'static str),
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
