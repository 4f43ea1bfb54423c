//! Reading and writing matrices as NumPy `.npy` files (float64 out; float64, float32, integer or bool in).

use std::path::Path;

use nalgebra::DMatrix;

use crate::DecoderError;

fn io_err(path: &Path, e: impl std::fmt::Display) -> DecoderError {
    DecoderError::Io(format!("{}: {e}", path.display()))
}

/// Reads a 0-, 1- or 2-d array as a matrix (a scalar is 1 x 1, a vector of n is n x 1), converting any
/// numeric dtype to f64. C and Fortran order are both accepted.
pub fn read_matrix(path: &Path) -> Result<DMatrix<f64>, DecoderError> {
    let bytes = std::fs::read(path).map_err(|e| io_err(path, e))?;
    let npy = npyz::NpyFile::new(&bytes[..]).map_err(|e| io_err(path, e))?;
    let shape = npy.shape().to_vec();
    let fortran = matches!(npy.order(), npyz::Order::Fortran);
    let (rows, cols) = match shape.as_slice() {
        [] => (1, 1),
        [n] => (*n as usize, 1),
        [r, c] => (*r as usize, *c as usize),
        other => {
            return Err(DecoderError::Shape(format!(
                "{}: expected at most 2 dimensions, found shape {other:?}",
                path.display()
            )));
        }
    };
    let values = read_values(npy).map_err(|e| io_err(path, e))?;
    if values.len() != rows * cols {
        return Err(io_err(path, "data shorter than its shape"));
    }
    Ok(if fortran {
        DMatrix::from_column_slice(rows, cols, &values)
    } else {
        DMatrix::from_row_slice(rows, cols, &values)
    })
}

fn read_values(npy: npyz::NpyFile<&[u8]>) -> Result<Vec<f64>, String> {
    macro_rules! attempt {
        ($npy:ident, $($t:ty),*) => {{
            let mut npy = $npy;
            $(
                match npy.try_data::<$t>() {
                    Ok(reader) => {
                        return reader
                            .into_iter()
                            .map(|v| v.map(|v| v as f64).map_err(|e| e.to_string()))
                            .collect();
                    }
                    Err(back) => npy = back,
                }
            )*
            match npy.try_data::<bool>() {
                Ok(reader) => reader
                    .into_iter()
                    .map(|v| v.map(|b| if b { 1.0 } else { 0.0 }).map_err(|e| e.to_string()))
                    .collect(),
                Err(npy) => Err(format!("unsupported dtype {:?}", npy.dtype())),
            }
        }};
    }
    attempt!(npy, f64, f32, i64, i32, i16, i8, u64, u32, u16, u8)
}

/// Writes a matrix as a float64 array of shape `shape` (its element count must match; row-major).
pub fn write_matrix(path: &Path, m: &DMatrix<f64>, shape: &[u64]) -> Result<(), DecoderError> {
    use npyz::WriterBuilder;
    let file = std::fs::File::create(path).map_err(|e| io_err(path, e))?;
    let mut w = npyz::WriteOptions::<f64>::new()
        .default_dtype()
        .shape(shape)
        .writer(std::io::BufWriter::new(file))
        .begin_nd()
        .map_err(|e| io_err(path, e))?;
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            w.push(&m[(r, c)]).map_err(|e| io_err(path, e))?;
        }
    }
    w.finish().map_err(|e| io_err(path, e))
}

/// Writes a matrix as a 2-d float64 array.
pub fn write_2d(path: &Path, m: &DMatrix<f64>) -> Result<(), DecoderError> {
    write_matrix(path, m, &[m.nrows() as u64, m.ncols() as u64])
}
