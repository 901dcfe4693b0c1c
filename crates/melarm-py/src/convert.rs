//! numpy in and out: every conversion and shape check of the bindings.
//!
//! An input is "one item" (shape `item`, e.g. `(7,)`) or "a batch" (shape
//! `(..., *item)`); the leading shape is carried through to the outputs.
//! float64 numpy arrays are read in place (C-contiguous) or copied once
//! (strided); anything else goes through `numpy.asarray` and must then have
//! an integer or floating dtype, which is cast to float64. Complex, boolean,
//! string and object data are refused with a `ValueError`.
//!
//! One item has a fast path ([`input`]): a float64 array of exactly the
//! item's shape is read value by value, with no view, borrow or copy, and
//! its result is written into a new array of the output's shape; a single
//! call then costs little more than the computation. Batches go through
//! [`drive_flat`] (the flat core kernels, `melarm_core::batch::*_into`) or
//! [`drive_rows`] (item by item), with the GIL released and over threads.

use melarm_core::Error;
use melarm_core::batch::BatchError;
use numpy::ndarray::{Array, IxDyn};
use numpy::prelude::*;
use numpy::{PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyModule, PyString, PyTuple};

use crate::errors::{self, At};
use crate::fastnp;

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
    /// Number of items (1 for a single item); read by the `bench` timer.
    #[cfg_attr(not(feature = "bench"), allow(dead_code))]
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

/// The fast path of one item: a float64 numpy array of exactly the item's
/// shape ([`fastnp::read_array`]) or a list or tuple of numbers of that shape
/// ([`fastnp::read_seq`]); `None` for anything else (then [`items`]).
#[inline(always)]
pub(crate) fn exact<const W: usize>(obj: &Bound<'_, PyAny>, item: &[usize]) -> Option<[f64; W]> {
    let mut v = [0.0; W];
    (fastnp::read_array(obj, item, &mut v) || fastnp::read_seq(obj, item, &mut v)).then_some(v)
}

/// Exactly one item of shape `item` (no batch), as float64 values in C
/// order, by the fast path of [`input`] when it applies, else by
/// [`one_item`] (the same values, the same errors).
///
/// # Errors
/// As [`one_item`].
#[inline]
pub(crate) fn one_fixed<const W: usize>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    item: &[usize],
) -> PyResult<[f64; W]> {
    if let Some(v) = exact::<W>(obj, item) {
        return Ok(v);
    }
    let v = one_item(obj, name, item)?;
    let mut out = [0.0; W];
    out.copy_from_slice(&v);
    Ok(out)
}

/// One input argument: a single item of `W` values, or a batch.
pub(crate) enum Input<'py, const W: usize> {
    /// One item (shape `item`), its values in C order.
    One([f64; W]),
    /// A batch (shape `(..., *item)` with at least one leading axis).
    Many(Items<'py>),
}

/// Converts `obj` to one item or a batch of shape `item` (`W` values per
/// item): a float64 array of exactly that shape is read directly, anything
/// else goes through [`items`] (same values, same errors).
///
/// # Errors
/// As [`items`].
#[inline]
pub(crate) fn input<'py, const W: usize>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    item: &[usize],
) -> PyResult<Input<'py, W>> {
    if let Some(v) = exact::<W>(obj, item) {
        return Ok(Input::One(v));
    }
    let it = items(obj, name, item)?;
    if it.single() {
        let mut v = [0.0; W];
        v.copy_from_slice(it.data());
        Ok(Input::One(v))
    } else {
        Ok(Input::Many(it))
    }
}

impl<const W: usize> Input<'_, W> {
    /// Leading (batch) shape; empty for one item.
    pub(crate) fn lead(&self) -> &[usize] {
        match self {
            Input::One(_) => &[],
            Input::Many(it) => &it.lead,
        }
    }

    /// A `Send` accessor of items by index; one item broadcasts.
    pub(crate) fn rows(&self) -> Rows<'_> {
        match self {
            Input::One(v) => Rows {
                data: v,
                width: W,
                step: 0,
            },
            Input::Many(it) => it.rows(),
        }
    }

    /// The items as flat rows for a core `*_into` kernel; one item
    /// broadcasts.
    pub(crate) fn flat(&self) -> Flat<'_, W> {
        match self {
            Input::One(v) => Flat {
                rows: core::slice::from_ref(v),
                single: true,
            },
            Input::Many(it) => Flat {
                rows: it.data().as_chunks::<W>().0,
                single: false,
            },
        }
    }
}

/// The common leading shape of two inputs: equal, or one of them a single
/// item.
pub(crate) fn broadcast<'a>(
    a: &'a [usize],
    an: &str,
    b: &'a [usize],
    bn: &str,
) -> PyResult<&'a [usize]> {
    // Emptiness first: comparing two empty slices calls memcmp on their
    // dangling pointers, which costs tens of nanoseconds on CPUs whose
    // masked loads trap on an unmapped page.
    if b.is_empty() || a == b {
        Ok(a)
    } else if a.is_empty() {
        Ok(b)
    } else {
        Err(PyValueError::new_err(format!(
            "{an} and {bn} have different batch shapes {a:?} and {b:?} \
             (they must be equal, or one of them a single item)"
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

/// A new, uninitialised float64 numpy array of shape `lead + item`
/// (`numpy.empty`: the batch kernels write every value, so nothing is
/// zeroed first), with its values as a mutable C-order slice for `fill`.
///
/// # Errors
/// numpy's own (out of memory), and `fill`'s.
pub(crate) fn new_array<'py>(
    py: Python<'py>,
    lead: &[usize],
    item: &[usize],
    fill: impl FnOnce(&mut [f64]) -> PyResult<()>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let shape: Vec<usize> = lead.iter().chain(item).copied().collect();
    let a = numpy_module(py)?
        .getattr(intern!(py, "empty"))?
        .call1((PyTuple::new(py, shape)?,))?
        .cast_into::<PyArrayDyn<f64>>()?;
    {
        let internal =
            |e: &dyn std::fmt::Display| PyValueError::new_err(format!("internal error: {e}"));
        let mut rw = a.try_readwrite().map_err(|e| internal(&e))?;
        fill(rw.as_slice_mut().map_err(|e| internal(&e))?)?;
    }
    Ok(a)
}

/// A new float64 numpy array of shape `item` holding a copy of `data` (one
/// item's output, or a small result): one numpy allocation and one copy,
/// no intermediate ([`fastnp::new_array`]).
///
/// # Errors
/// numpy's own (out of memory); an internal error if `data` does not have
/// the shape's length.
#[inline(always)]
pub(crate) fn out_one<'py>(
    py: Python<'py>,
    item: &[usize],
    data: &[f64],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    // A length that does not fit the shape takes the general path, which
    // refuses it with an internal shape error.
    match fastnp::new_array(py, item, data) {
        Some(a) => a,
        None => out_array(py, &[], item, data.to_vec()),
    }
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

/// Which of `words` `obj` is, by identity with their interned strings
/// (Python interns a string literal spelled like an identifier, such as
/// `"nan"`, so a call that spells the word out is matched here with no
/// string work). `None` otherwise: the caller then reads the string (under
/// the 3.10 limited API, its cached UTF-8, no copy).
#[inline]
pub(crate) fn same_word<const N: usize>(
    obj: &Borrowed<'_, '_, PyAny>,
    words: [&Bound<'_, PyString>; N],
) -> Option<usize> {
    words.iter().position(|w| obj.is(*w))
}

/// The `errors=` argument, parsed by [`mode`] (an interned word first,
/// [`same_word`]).
pub(crate) struct ModeArg(pub(crate) Mode);

impl ModeArg {
    /// The default, `errors="raise"`.
    pub(crate) const RAISE: ModeArg = ModeArg(Mode::Raise);
}

impl<'a, 'py> FromPyObject<'a, 'py> for ModeArg {
    type Error = PyErr;
    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let py = obj.py();
        match same_word(&obj, [intern!(py, "raise"), intern!(py, "nan")]) {
            Some(0) => Ok(ModeArg(Mode::Raise)),
            Some(_) => Ok(ModeArg(Mode::Nan)),
            // Any other string by value (or a TypeError for a non-string).
            None => Ok(ModeArg(mode(&obj.cast::<PyString>()?.to_cow()?)?)),
        }
    }
}

/// Whether a failing item gets NaN outputs rather than an exception: under
/// [`Mode::Nan`], except for a function that does not serve the arm at all
/// ([`Error::ChainUnsupported`]): that fails every item alike, and a batch
/// of NaN would hide it.
pub(crate) fn nan_ok(mode: Mode, e: &Error) -> bool {
    mode == Mode::Nan && !matches!(e, Error::ChainUnsupported { .. })
}

/// One item's output from the core's single call (no batch): a new array
/// of shape `item` holding its values, NaN values under [`Mode::Nan`] for a
/// failure [`nan_ok`] lets through, or the call's error raised. The single
/// call itself rather than a batch call of one item: a batch smaller than
/// one SIMD vector runs that same call, but inside the batch's dispatch to
/// its SIMD level, length checks and row copies.
///
/// # Errors
/// The call's error (raised as its Python exception), or numpy's own (out
/// of memory).
#[inline(always)]
pub(crate) fn one_out<'py, const W: usize>(
    py: Python<'py>,
    mode: Mode,
    item: &[usize],
    r: Result<[f64; W], Error>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    match r {
        Ok(v) => out_one(py, item, &v),
        Err(e) if nan_ok(mode, &e) => out_one(py, item, &[f64::NAN; W]),
        Err(e) => Err(errors::to_pyerr(py, e, At::SINGLE)),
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

/// The first failure of a batch: its global item index and its error.
type First = Option<(usize, Error)>;

/// Runs `f` on every job, over up to `threads` threads (the caller's
/// thread takes jobs too), and returns the results in job order. A queue of
/// jobs that every thread takes from until it is empty: a thread that
/// cannot be started leaves its jobs to the others. Touches no Python
/// object (run it detached).
fn run_parts<J: Send, R: Send>(jobs: Vec<J>, threads: usize, f: impl Fn(J) -> R + Sync) -> Vec<R> {
    if threads <= 1 || jobs.len() <= 1 {
        return jobs.into_iter().map(f).collect();
    }
    let count = jobs.len();
    let queue = std::sync::Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let worker = || -> Vec<(usize, R)> {
        let mut done = Vec::new();
        loop {
            let job = queue.lock().unwrap_or_else(|p| p.into_inner()).pop();
            let Some((k, j)) = job else { break };
            done.push((k, f(j)));
        }
        done
    };
    let mut slots: Vec<Option<R>> = (0..count).map(|_| None).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = (1..threads)
            .filter_map(|_| std::thread::Builder::new().spawn_scoped(s, worker).ok())
            .collect();
        let mut all = worker();
        for h in handles {
            // Item code does not panic; if it ever did, pass it on.
            all.extend(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        }
        for (k, r) in all {
            slots[k] = Some(r);
        }
    });
    // Every job ran once: the queue is empty only when all were taken.
    slots.into_iter().flatten().collect()
}

/// The thread split of every batch of `n` items: `(base, len)` of each
/// contiguous part, one per thread ([`threads_for`]).
fn split_ranges(n: usize) -> (Vec<(usize, usize)>, usize) {
    let threads = threads_for(n);
    let chunk = n.div_ceil(threads).max(1);
    let ranges = (0..n)
        .step_by(chunk)
        .map(|base| (base, chunk.min(n - base)))
        .collect();
    (ranges, threads)
}

/// The thread split of every batch: `n` items whose outputs are `K`
/// buffers of `widths[k]` values of `T` per item. Large batches split the
/// buffers into contiguous parts, one per thread (the caller's thread
/// takes one too), so every output is written once, in place, and nothing
/// is buffered in between. `part(base, bufs)` computes items `base..base +
/// len` into `bufs` and returns its first failure (global index). The
/// result is the smallest index over the parts: the failure a serial run
/// finds first. Touches no Python object (run it detached).
fn split_run<T, const K: usize, P>(
    n: usize,
    outs: [&mut [T]; K],
    widths: [usize; K],
    part: P,
) -> First
where
    T: Send,
    P: Fn(usize, [&mut [T]; K]) -> First + Sync,
{
    let (ranges, threads) = split_ranges(n);
    if ranges.len() <= 1 {
        return part(0, outs);
    }
    let mut rest = outs;
    let jobs: Vec<(usize, [&mut [T]; K])> = ranges
        .iter()
        .map(|&(base, len)| {
            let p: [&mut [T]; K] = core::array::from_fn(|j| {
                let (a, b) = std::mem::take(&mut rest[j]).split_at_mut(len * widths[j]);
                rest[j] = b;
                a
            });
            (base, p)
        })
        .collect();
    run_parts(jobs, threads, |(base, p)| part(base, p))
        .into_iter()
        .flatten()
        .min_by_key(|(i, _)| *i)
}

/// Runs `item(i)` for every one of the `n` items of a batch of shape `lead`
/// and writes each result (or `None`, for the writer to fill NaN, for a
/// failure under [`Mode::Nan`]) straight into `K` output buffers of
/// `widths[k]` values of `T` per item: `write(r, rows)` gets the item's row
/// of each buffer. GIL released for a batch, which touches no Python
/// object; large batches split over threads ([`split_run`]); the first
/// failure under [`Mode::Raise`] (smallest index, as a serial run finds
/// it) becomes the Python exception.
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
    let n: usize = lead.iter().product();
    // One part: items base..base + len into the part's buffers.
    let part = |base: usize, bufs: [&mut [T]; K]| -> First {
        let len = if K == 0 {
            0
        } else {
            bufs[0].len() / widths[0].max(1)
        };
        let mut rest = bufs;
        for k in 0..len {
            let mut rows: [&mut [T]; K] = core::array::from_fn(|j| {
                let (row, tail) = std::mem::take(&mut rest[j]).split_at_mut(widths[j]);
                rest[j] = tail;
                row
            });
            match item(base + k) {
                Ok(r) => write(Some(&r), &mut rows),
                Err(e) if nan_ok(mode, &e) => write(None, &mut rows),
                Err(e) => return Some((base + k, e)),
            }
        }
        None
    };
    let res = released(py, lead, || split_run(n, outs, widths, part));
    match res {
        None => Ok(()),
        Some((i, e)) => Err(item_error(py, lead, i, e)),
    }
}

/// Runs `run` with the GIL released for a batch (a non-empty `lead`); a
/// single item runs as it is, where releasing would cost more than the call.
fn released<R: Send>(py: Python<'_>, lead: &[usize], run: impl FnOnce() -> R + Send) -> R {
    if lead.is_empty() {
        run()
    } else {
        py.detach(run)
    }
}

/// Items per call of a core `*_into` kernel when the batch goes through a
/// stack buffer ([`blocks`]): an input that broadcasts, or an output that is
/// scattered into several arrays. Small enough for the buffers to stay in
/// L1, large enough to amortise the call and fill a kernel's SIMD lanes.
pub(crate) const BLOCK: usize = 64;

/// A batch through a flat core kernel (`melarm_core::batch::*_into`: rows
/// in, rows out, NaN rows for failing items, the first failure returned
/// after every row is written), with the contract of [`drive_rows`]: GIL
/// released for a batch, large batches split over threads ([`split_run`]:
/// each part is one kernel call, or [`blocks`] of them), the first failure
/// raised under [`Mode::Raise`], NaN rows kept under [`Mode::Nan`].
///
/// `part(base, bufs)` computes items `base..base + len` into `K` output
/// buffers of `widths[k]` values per item; its error's index is relative to
/// `base`. The core fills rows in place, so the batch needs no per-item
/// `Result` and the kernels vectorise across items.
pub(crate) fn drive_flat<const K: usize, P>(
    py: Python<'_>,
    lead: &[usize],
    mode: Mode,
    outs: [&mut [f64]; K],
    widths: [usize; K],
    part: P,
) -> PyResult<()>
where
    P: Fn(usize, [&mut [f64]; K]) -> Result<(), BatchError> + Sync,
{
    let n: usize = lead.iter().product();
    let res = released(py, lead, || {
        split_run(n, outs, widths, |base, bufs| {
            part(base, bufs).err().map(|e| (base + e.index, e.error))
        })
    });
    match res {
        None => Ok(()),
        Some((_, e)) if nan_ok(mode, &e) => Ok(()),
        Some((i, e)) => Err(item_error(py, lead, i, e)),
    }
}

/// Flat rows of one input for a core `*_into` kernel; a single item
/// broadcasts (see [`Flat::block`]).
#[derive(Clone, Copy)]
pub(crate) struct Flat<'a, const W: usize> {
    rows: &'a [[f64; W]],
    single: bool,
}

impl<'a, const W: usize> Flat<'a, W> {
    /// Whether this is one item used for every item of the batch.
    pub(crate) fn single(&self) -> bool {
        self.single
    }

    /// Rows `start..start + len` of a batch input (not [`Flat::single`]).
    #[inline(always)]
    pub(crate) fn range(&self, start: usize, len: usize) -> &'a [[f64; W]] {
        &self.rows[start..start + len]
    }

    /// A stack buffer for [`Flat::block`]: the single item in every row
    /// (filled once per part), else unused.
    #[inline(always)]
    pub(crate) fn buffer(&self) -> [[f64; W]; BLOCK] {
        if self.single {
            [self.rows[0]; BLOCK]
        } else {
            [[0.0; W]; BLOCK]
        }
    }

    /// Rows `start..start + len` (`len <= BLOCK`): the input's own rows, or
    /// the single item repeated (from `buf`, made by [`Flat::buffer`]).
    #[inline(always)]
    pub(crate) fn block<'b>(
        &self,
        buf: &'b [[f64; W]; BLOCK],
        start: usize,
        len: usize,
    ) -> &'b [[f64; W]]
    where
        'a: 'b,
    {
        if self.single {
            &buf[..len]
        } else {
            &self.rows[start..start + len]
        }
    }
}

/// Runs `f(i, rows)` over `out` (items `base..`, `O` values each) in blocks
/// of at most [`BLOCK`] rows, `i` the item index of a block's first row;
/// returns the first failure with its index relative to `base`, as one
/// kernel call over all of `out` would.
#[inline(always)]
pub(crate) fn blocks<const O: usize>(
    base: usize,
    out: &mut [f64],
    mut f: impl FnMut(usize, &mut [[f64; O]]) -> Result<(), BatchError>,
) -> Result<(), BatchError> {
    let (rows, _) = out.as_chunks_mut::<O>();
    let mut first: Option<BatchError> = None;
    for (k, chunk) in rows.chunks_mut(BLOCK).enumerate() {
        let start = k * BLOCK;
        if let Err(e) = f(base + start, chunk)
            && first.is_none()
        {
            first = Some(BatchError {
                index: start + e.index,
                error: e.error,
            });
        }
    }
    first.map_or(Ok(()), Err)
}

/// The thread split of [`drive_flat`] over one output buffer of `O` values
/// per item, without the Python side: for timing a kernel alone
/// (`_kernel_seconds`). `f(start, rows)` computes items `start..` into
/// `rows`.
#[cfg(feature = "bench")]
pub(crate) fn kernel_split<const O: usize>(
    n: usize,
    out: &mut [f64],
    f: impl Fn(usize, &mut [[f64; O]]) -> Result<(), BatchError> + Sync,
) -> First {
    split_run(n, [out], [O], |base, [o]| {
        f(base, rows_mut::<O>(o))
            .err()
            .map(|e| (base + e.index, e.error))
    })
}

/// Flat rows of an output buffer (`O` values per item).
#[inline(always)]
pub(crate) fn rows_mut<const O: usize>(out: &mut [f64]) -> &mut [[f64; O]] {
    out.as_chunks_mut::<O>().0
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
