//! Conversion between [`KfParams`] and the wire message [`DecoderParams`].

use aibmi_proto::DecoderParams;
use nalgebra::DMatrix;

use crate::DecoderError;
use crate::params::KfParams;
use crate::stats::SufficientStats;

fn flat(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

/// The message for `params` at `version`.
pub fn to_message(params: &KfParams, version: u64) -> DecoderParams {
    DecoderParams {
        version,
        n_obs: params.n_obs() as u16,
        r: flat(&params.stats.r),
        s: flat(&params.stats.s),
        t: flat(&params.stats.t),
        n: params.stats.n,
        a: flat(&params.a),
        w: flat(&params.w),
        p: flat(&params.p),
        k: flat(&params.k),
    }
}

/// The parameters a message carries (shapes checked).
pub fn from_message(m: &DecoderParams) -> Result<KfParams, DecoderError> {
    aibmi_proto::Message::validate(m).map_err(|e| DecoderError::Shape(e.0))?;
    let n = m.n_obs as usize;
    let params = KfParams {
        stats: SufficientStats {
            r: DMatrix::from_row_slice(7, 7, &m.r),
            s: DMatrix::from_row_slice(n, 7, &m.s),
            t: DMatrix::from_row_slice(n, n, &m.t),
            n: m.n,
        },
        a: DMatrix::from_row_slice(7, 7, &m.a),
        w: DMatrix::from_row_slice(7, 7, &m.w),
        p: DMatrix::from_row_slice(7, 7, &m.p),
        k: DMatrix::from_row_slice(7, n, &m.k),
    };
    params.validate()?;
    Ok(params)
}
