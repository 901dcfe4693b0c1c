//! numpy in and out: every conversion and shape check of the bindings.
//!
//! An input is "one item" (shape `item`, e.g. `(7,)`) or "a batch" (shape
//! `(..., *item)`); the leading shape is carried through to the outputs.
//! float64 numpy arrays are read in place (C-contiguous) or copied once
//! (strided); anything else goes through `numpy.asarray` and must then have
//! an integer or floating dtype, which is cast to float64. Complex, boolean,
//! string and object data are refused with a `ValueError`.

use melarm_core::Error;
use melarm_core::batch::BatchError;
use numpy::ndarray::{Array, IxDyn};
use numpy::prelude::*;
use numpy::{PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyModule;

use crate::errors::{self, At};

static NUMPY: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

fn numpy_module(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    NUMPY
        .get_or_try_init(py, || Ok(py.import("numpy")?.unbind()))
        .map(|m| m.bind(py))
}

/// `(7,)` or `(N, 7)` style description for messages.
fn shape_text(item: &[usize]) -> String {
    let one = item.iter().map(|d| d.to_string()).collect::<Vec<_>>();
    let single = if one.len() == 1 {
        format!("({},)", one[0])
    } else {
        format!("({})", one.join(", "))
    };
    format!("{single} or (N, {})", one.join(", "))
}

/// A float64 view of one input: its data in C order and its leading shape.
pub(crate) struct Items<'py> {
    arr: PyReadonlyArrayDyn<'py, f64>,
    owned: Option<Vec<f64>>,
    /// Leading (batch) shape; empty for a single item.
    pub(crate) lead: Vec<usize>,
    /// Number of items (1 for a single item).
    pub(crate) n: usize,
    /// Values per item.
    pub(crate) width: usize,
}

impl Items<'_> {
    /// All values, C order.
    pub(crate) fn data(&self) -> &[f64] {
        match &self.owned {
            Some(v) => v,
            // Contiguity was checked when `owned` was left empty.
            None => self.arr.as_slice().unwrap_or(&[]),
        }
    }

    /// A `Send` accessor of items by index; a single item broadcasts.
    pub(crate) fn rows(&self) -> Rows<'_> {
        Rows {
            data: self.data(),
            width: self.width,
            step: if self.lead.is_empty() { 0 } else { self.width },
        }
    }

    /// Whether this is one item (no leading shape).
    pub(crate) fn single(&self) -> bool {
        self.lead.is_empty()
    }
}

/// Items of one input by index, without the Python objects (so it can cross
/// `Python::detach`).
#[derive(Clone, Copy)]
pub(crate) struct Rows<'a> {
    data: &'a [f64],
    width: usize,
    step: usize,
}

impl<'a> Rows<'a> {
    #[inline(always)]
    pub(crate) fn get(&self, i: usize) -> &'a [f64] {
        let s = i * self.step;
        &self.data[s..s + self.width]
    }
}

/// Converts `obj` to float64 items of shape `item`.
///
/// # Errors
/// `ValueError` for a dtype that is not integer or floating after
/// `numpy.asarray`, or a shape that is not `item` or `(..., *item)`; numpy's
/// own error for something it cannot make an array of.
pub(crate) fn items<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    item: &[usize],
) -> PyResult<Items<'py>> {
    let arr: Bound<'py, PyArrayDyn<f64>> = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a.clone(),
        Err(_) => to_float_array(obj, name)?,
    };
    let shape = arr.shape();
    let k = item.len();
    if shape.len() < k || shape[shape.len() - k..] != *item {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {}, got shape {:?}",
            shape_text(item),
            shape
        )));
    }
    let lead = shape[..shape.len() - k].to_vec();
    let n = lead.iter().product();
    let width = item.iter().product();
    let ro = arr
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("{name}: cannot read the array: {e}")))?;
    // `as_slice` also accepts Fortran order; the items need C order.
    let owned = if arr.is_c_contiguous() && ro.as_slice().is_ok() {
        None
    } else {
        Some(ro.as_array().iter().copied().collect())
    };
    Ok(Items {
        arr: ro,
        owned,
        lead,
        n,
        width,
    })
}

#[cold]
fn to_float_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let np = numpy_module(py)?;
    let a = np.call_method1("asarray", (obj,))?;
    let ua = a.cast::<PyUntypedArray>()?;
    let dtype = ua.dtype();
    match dtype.kind() {
        b'i' | b'u' | b'f' => {}
        _ => {
            return Err(PyValueError::new_err(format!(
                "{name} must hold real numbers (it is converted to float64), \
                 got an array of dtype {}",
                dtype.str()?
            )));
        }
    }
    let f = a.call_method1("astype", (np.getattr("float64")?,))?;
    Ok(f.cast_into::<PyArrayDyn<f64>>()?)
}

/// A fixed-size parameter vector (one item, no batch).
pub(crate) fn fixed<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N]> {
    let it = items(obj, name, &[N])?;
    if !it.single() {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({N},), got a batch of shape {:?}",
            it.lead
        )));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(it.data());
    Ok(out)
}

/// A shape as Python spells it: `(3,)`, `(3, 3)`, `()`.
fn tuple_text(shape: &[usize]) -> String {
    match shape {
        [d] => format!("({d},)"),
        _ => {
            let s: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
            format!("({})", s.join(", "))
        }
    }
}

/// Exactly one item of shape `item` (no batch), as float64 values in C
/// order.
///
/// # Errors
/// `ValueError` for any other shape or a dtype that is not integer or
/// floating; numpy's own error for something it cannot make an array of.
pub(crate) fn one_item(obj: &Bound<'_, PyAny>, name: &str, item: &[usize]) -> PyResult<Vec<f64>> {
    let arr: Bound<'_, PyArrayDyn<f64>> = match obj.cast::<PyArrayDyn<f64>>() {
        Ok(a) => a.clone(),
        Err(_) => to_float_array(obj, name)?,
    };
    if arr.shape() != item {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape {}, got shape {}",
            tuple_text(item),
            tuple_text(arr.shape())
        )));
    }
    let ro = arr
        .try_readonly()
        .map_err(|e| PyValueError::new_err(format!("{name}: cannot read the array: {e}")))?;
    Ok(ro.as_array().iter().copied().collect())
}

/// The common leading shape of two inputs: equal, or one of them single.
pub(crate) fn broadcast(a: &Items<'_>, an: &str, b: &Items<'_>, bn: &str) -> PyResult<Vec<usize>> {
    if a.lead == b.lead || b.single() {
        Ok(a.lead.clone())
    } else if a.single() {
        Ok(b.lead.clone())
    } else {
        Err(PyValueError::new_err(format!(
            "{an} and {bn} have different batch shapes {:?} and {:?} \
             (they must be equal, or one of them a single item)",
            a.lead, b.lead
        )))
    }
}

/// A float64 numpy array of shape `lead + item` owning `data` (no copy).
pub(crate) fn out_array<'py>(
    py: Python<'py>,
    lead: &[usize],
    item: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape: Vec<usize> = lead.iter().chain(item).copied().collect();
    let a = Array::from_shape_vec(IxDyn(&shape), data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py))
}

/// How a batch treats an item whose computation fails.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Mode {
    /// Raise on the first failing item, naming its index.
    Raise,
    /// Fill the failing item's outputs with NaN.
    Nan,
}

/// Parses `errors="raise" | "nan"`.
pub(crate) fn mode(errors: &str) -> PyResult<Mode> {
    match errors {
        "raise" => Ok(Mode::Raise),
        "nan" => Ok(Mode::Nan),
        other => Err(PyValueError::new_err(format!(
            "errors must be \"raise\" or \"nan\", got {other:?}"
        ))),
    }
}

/// The Python exception for item `i` of a batch of shape `lead` (a single
/// item, `lead` empty, names no index).
fn item_error(py: Python<'_>, lead: &[usize], i: usize, e: Error) -> PyErr {
    let at = if lead.is_empty() {
        At::SINGLE
    } else {
        At {
            index: Some(i),
            lead,
        }
    };
    errors::to_pyerr(py, e, at)
}

/// Fewest items worth a thread of their own (a thread costs some tens of
/// microseconds to start; the cheapest item about 0.1 us).
const MIN_ITEMS_PER_THREAD: usize = 16_384;

/// Most threads a batch may use: `MELARM_NUM_THREADS` if set to a positive
/// integer (1 turns threading off), else the available parallelism. Read
/// once per process.
fn max_threads() -> usize {
    static MAX: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *MAX.get_or_init(|| {
        std::env::var("MELARM_NUM_THREADS")
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&t| t > 0)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
    })
}

/// How many threads a batch of `n` items uses.
fn threads_for(n: usize) -> usize {
    max_threads().min(n / MIN_ITEMS_PER_THREAD).max(1)
}

/// Runs `item(i)` for every item and writes each result (or `None`, for
/// the writer to fill NaN, for a failure under [`Mode::Nan`]) straight into
/// `K` output buffers of `widths[k]` values of `T` per item: `write(r,
/// rows)` gets the item's row of each buffer. Batches run with the GIL
/// released and touch no Python object. Large batches split the buffers into contiguous chunks, one
/// per thread, so nothing is buffered in between (a 5,000,000-posture `fk`
/// needs its 1.44 GB of output and no more). GIL released for a batch; the
/// first failure under [`Mode::Raise`] (smallest index, as a serial run
/// finds it) becomes the Python exception.
pub(crate) fn drive_rows<T, R, F, W, const K: usize>(
    py: Python<'_>,
    lead: &[usize],
    mode: Mode,
    outs: [&mut [T]; K],
    widths: [usize; K],
    item: F,
    write: W,
) -> PyResult<()>
where
    T: Send,
    F: Fn(usize) -> Result<R, Error> + Sync,
    W: Fn(Option<&R>, &mut [&mut [T]; K]) + Sync,
{
    // The item count is the first buffer's rows (every buffer has as many).
    let n = if K == 0 {
        0
    } else {
        outs[0].len() / widths[0].max(1)
    };
    let threads = threads_for(n);
    // One chunk: items base..base + len into the chunk's buffers.
    let run_chunk = |base: usize, mut bufs: [&mut [T]; K]| -> Option<(usize, Error)> {
        let len = if K == 0 {
            0
        } else {
            bufs[0].len() / widths[0].max(1)
        };
        let mut rest = bufs.each_mut().map(std::mem::take);
        for k in 0..len {
            let mut rows: [&mut [T]; K] = core::array::from_fn(|j| {
                let (row, tail) = std::mem::take(&mut rest[j]).split_at_mut(widths[j]);
                rest[j] = tail;
                row
            });
            match item(base + k) {
                Ok(r) => write(Some(&r), &mut rows),
                Err(_) if mode == Mode::Nan => write(None, &mut rows),
                Err(e) => return Some((base + k, e)),
            }
        }
        None
    };
    let run = || -> Option<(usize, Error)> {
        if threads <= 1 {
            return run_chunk(0, outs);
        }
        let chunk = n.div_ceil(threads);
        let mut rest = outs;
        let mut parts: Vec<(usize, [&mut [T]; K])> = Vec::with_capacity(threads);
        let mut base = 0;
        while base < n {
            let len = chunk.min(n - base);
            let part: [&mut [T]; K] = core::array::from_fn(|j| {
                let (a, b) = std::mem::take(&mut rest[j]).split_at_mut(len * widths[j]);
                rest[j] = b;
                a
            });
            parts.push((base, part));
            base += len;
        }
        // A queue of chunks that every thread (the caller's too) takes from
        // until it is empty: a thread that cannot be started leaves its
        // chunks to the others.
        let queue = std::sync::Mutex::new(parts);
        let worker = || -> Option<(usize, Error)> {
            let mut first: Option<(usize, Error)> = None;
            loop {
                let job = queue.lock().unwrap_or_else(|p| p.into_inner()).pop();
                let Some((b, p)) = job else { break };
                if let Some(e) = run_chunk(b, p)
                    && first.as_ref().is_none_or(|f| e.0 < f.0)
                {
                    first = Some(e);
                }
            }
            first
        };
        let mut firsts: Vec<Option<(usize, Error)>> = Vec::new();
        std::thread::scope(|s| {
            let handles: Vec<_> = (1..threads)
                .filter_map(|_| std::thread::Builder::new().spawn_scoped(s, worker).ok())
                .collect();
            firsts.push(worker());
            for h in handles {
                firsts.push(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
            }
        });
        firsts.into_iter().flatten().min_by_key(|(i, _)| *i)
    };
    let batch = !lead.is_empty();
    let res = if batch { py.detach(run) } else { run() };
    match res {
        None => Ok(()),
        Some((i, e)) => Err(item_error(py, lead, i, e)),
    }
}

/// Runs a flat core batch (`melarm_core::batch::*_into`: `I` values per
/// input row, `O` per output row, NaN rows for failing items, the first
/// failure returned) over `input` into `out`, with the same contract as
/// [`drive_rows`]: GIL released for a batch, large batches split over threads
/// (each chunk's first failure shifted to its global index, the smallest
/// kept, so the error is the one a serial run reports), the first failure
/// raised under [`Mode::Raise`], NaN rows kept under [`Mode::Nan`].
///
/// The core fills rows in place, so the batch needs no per-item `Result`
/// buffer and vectorises across items.
pub(crate) fn drive_flat<const I: usize, const O: usize, F>(
    py: Python<'_>,
    lead: &[usize],
    mode: Mode,
    input: &[f64],
    out: &mut [f64],
    f: F,
) -> PyResult<()>
where
    F: Fn(&[[f64; I]], &mut [[f64; O]]) -> Result<(), BatchError> + Send + Sync,
{
    let (rows_in, _) = input.as_chunks::<I>();
    let (rows_out, _) = out.as_chunks_mut::<O>();
    let n = rows_in.len();
    let threads = threads_for(n);
    let mut run = move || -> Result<(), BatchError> {
        if threads <= 1 {
            return f(rows_in, rows_out);
        }
        let chunk = n.div_ceil(threads);
        let shifted = |c: usize, r: Result<(), BatchError>| {
            r.err().map(|e| BatchError {
                index: e.index + c * chunk,
                error: e.error,
            })
        };
        let f = &f;
        let mut firsts: Vec<Option<BatchError>> = Vec::new();
        let mut failed = Vec::new();
        std::thread::scope(|s| {
            let mut parts = rows_in
                .chunks(chunk)
                .zip(rows_out.chunks_mut(chunk))
                .enumerate();
            let first = parts.next();
            let mut handles = Vec::new();
            for (c, (qi, qo)) in parts {
                match std::thread::Builder::new().spawn_scoped(s, move || shifted(c, f(qi, qo))) {
                    Ok(h) => handles.push(h),
                    // The chunk went down with the closure: redo it below.
                    Err(_) => failed.push(c),
                }
            }
            if let Some((c, (qi, qo))) = first {
                firsts.push(shifted(c, f(qi, qo)));
            }
            for h in handles {
                // The core does not panic; if it ever did, pass it on as
                // `drive_rows` does (through the scope) rather than lose it.
                firsts.push(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
            }
        });
        for c in failed {
            let end = ((c + 1) * chunk).min(n);
            let r = f(&rows_in[c * chunk..end], &mut rows_out[c * chunk..end]);
            firsts.push(shifted(c, r));
        }
        match firsts.into_iter().flatten().min_by_key(|e| e.index) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    };
    let batch = !lead.is_empty();
    let res = if batch { py.detach(run) } else { run() };
    match res {
        Ok(()) => Ok(()),
        Err(_) if mode == Mode::Nan => Ok(()),
        Err(BatchError { index, error }) => Err(item_error(py, lead, index, error)),
    }
}

/// Writes a 3-vector (or NaN) into row `i` of `out`.
#[inline(always)]
pub(crate) fn put3(out: &mut [f64], i: usize, v: Option<&melarm_core::Vec3>) {
    let o = &mut out[3 * i..3 * i + 3];
    match v {
        Some(v) => o.copy_from_slice(v.as_slice()),
        None => o.fill(f64::NAN),
    }
}

/// Writes a 3x3 matrix (or NaN) into row `i` of `out`, row-major as numpy
/// expects (nalgebra stores columns).
#[inline(always)]
pub(crate) fn put33(out: &mut [f64], i: usize, m: Option<&melarm_core::Mat3>) {
    let o = &mut out[9 * i..9 * i + 9];
    match m {
        Some(m) => {
            for r in 0..3 {
                for c in 0..3 {
                    o[3 * r + c] = m[(r, c)];
                }
            }
        }
        None => o.fill(f64::NAN),
    }
}

/// Writes seven joint values (or NaN) into row `i` of `out`.
#[inline(always)]
pub(crate) fn put7(out: &mut [f64], i: usize, v: Option<&melarm_core::Joints>) {
    let o = &mut out[7 * i..7 * i + 7];
    match v {
        Some(v) => o.copy_from_slice(v.as_slice()),
        None => o.fill(f64::NAN),
    }
}

/// A 3-vector from three values.
#[inline(always)]
pub(crate) fn vec3(s: &[f64]) -> melarm_core::Vec3 {
    melarm_core::Vec3::new(s[0], s[1], s[2])
}

/// A rotation from nine row-major values.
#[inline(always)]
pub(crate) fn mat3(s: &[f64]) -> melarm_core::Mat3 {
    melarm_core::Mat3::from_row_slice(s)
}

/// Seven joint values.
#[inline(always)]
pub(crate) fn joints(s: &[f64]) -> melarm_core::Joints {
    melarm_core::Joints::from_column_slice(s)
}
