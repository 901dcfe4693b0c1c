//! The fast paths of one item, in and out, on numpy's and CPython's C
//! structures directly: the one module of the bindings with `unsafe` code.
//!
//! A single call's own work is a few hundred nanoseconds or less, and the
//! safe numpy and pyo3 paths cost as much again: a dtype check that asks
//! numpy for its float64 descriptor on every call, a bounds check per
//! element read, and, for a result, a descriptor and type lookup before
//! numpy's allocation. Here numpy's ndarray type and float64 descriptor are
//! fetched once per process ([`Fast`]), an input array's shape, strides
//! and descriptor are read from its struct, a list's items by index, and a
//! result is one `PyArray_NewFromDescr` and one copy. Every function
//! returns `None` where it does not apply, and the caller then takes the
//! safe general path ([`crate::convert::items`]), which gives the same
//! values and raises the errors; so these paths change speed, not results.
#![allow(unsafe_code)]

use numpy::npyffi;
use numpy::prelude::*;
use numpy::{PyArrayDescr, PyArrayDyn};
use pyo3::ffi;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// What the fast paths need of numpy, fetched once per process: the
/// ndarray type, the float64 descriptor (numpy's own singleton, which every
/// float64 array made the usual ways shares) and the float64 scalar type.
/// numpy is never unloaded, so these stay valid.
struct Fast {
    array_type: Py<PyType>,
    f64_descr: Py<PyArrayDescr>,
    f64_scalar: Py<PyType>,
}

static FAST: PyOnceLock<Fast> = PyOnceLock::new();

/// [`Fast`], or `None` if numpy cannot be imported (the general path then
/// raises numpy's error).
#[inline]
fn fast(py: Python<'_>) -> Option<&Fast> {
    FAST.get_or_try_init(py, || -> PyResult<Fast> {
        // `get_type_object` loads numpy's API table (or fails, raising).
        let t = numpy::PyArray1::<f64>::zeros(py, 0, false).get_type();
        let f64_descr = numpy::dtype::<f64>(py);
        let f64_scalar = f64_descr.typeobj();
        Ok(Fast {
            array_type: t.unbind(),
            f64_descr: f64_descr.unbind(),
            f64_scalar: f64_scalar.unbind(),
        })
    })
    .ok()
}

/// One item from a numpy array into `v`: `obj` is a float64 ndarray (or
/// subclass) of exactly shape `item` (`(W,)`, or `(R, C)` with
/// `R * C == W`), any strides and alignment, read in place (no view,
/// borrow or copy). `false` for anything else (`v` is then unspecified).
#[inline(always)]
pub(crate) fn read_array<const W: usize>(
    obj: &Bound<'_, PyAny>,
    item: &[usize],
    v: &mut [f64; W],
) -> bool {
    read_array_opt(obj, item, v).is_some()
}

/// [`read_array`], `None` for `false`.
#[inline(always)]
fn read_array_opt<const W: usize>(
    obj: &Bound<'_, PyAny>,
    item: &[usize],
    v: &mut [f64; W],
) -> Option<()> {
    let py = obj.py();
    let np = fast(py)?;
    let p = obj.as_ptr();
    let array_type = np.array_type.as_ptr().cast::<ffi::PyTypeObject>();
    let descr = np.f64_descr.as_ptr().cast::<npyffi::PyArray_Descr>();
    // Safety: `p` is a live object; once it is known to be an ndarray its
    // struct is numpy's, with `nd` dimensions and strides; every element
    // the strides reach from `data` within the checked shape is in its
    // buffer, of the checked dtype (read unaligned: an unaligned array is
    // read as well).
    unsafe {
        let tp = ffi::Py_TYPE(p);
        if tp != array_type && ffi::PyType_IsSubtype(tp, array_type) == 0 {
            return None;
        }
        let f = &*npyffi::_PyArray_GET_ITEM_DATA(p.cast());
        // Pointer equality is the common case; an equivalent descriptor
        // (an unpickled array's own float64 instance) is accepted too, as
        // numpy's own dtype check does. A byte-swapped float64 is not.
        if f.descr != descr && npyffi::PY_ARRAY_API.PyArray_EquivTypes(py, f.descr, descr) == 0 {
            return None;
        }
        if f.nd < 0 || f.nd as usize != item.len() {
            return None;
        }
        let dims = std::slice::from_raw_parts(f.dimensions, item.len());
        if dims.iter().zip(item).any(|(&d, &w)| d as usize != w) {
            return None;
        }
        let strides = std::slice::from_raw_parts(f.strides, item.len());
        let data = f.data;
        match *item {
            [w] if w == W => {
                for (j, x) in v.iter_mut().enumerate() {
                    *x = data
                        .offset(j as isize * strides[0])
                        .cast::<f64>()
                        .read_unaligned();
                }
            }
            [r, c] if r * c == W => {
                for (k, x) in v.iter_mut().enumerate() {
                    let at = (k / c) as isize * strides[0] + (k % c) as isize * strides[1];
                    *x = data.offset(at).cast::<f64>().read_unaligned();
                }
            }
            _ => return None,
        }
        Some(())
    }
}

/// One number of a list or tuple: a Python `float` or `numpy.float64`
/// (its value), or an `int` of magnitude at most 2^53 (exactly a float64,
/// as numpy converts it). `None` for anything else (a `bool`, a larger
/// `int`, any other type).
#[inline]
fn number(np: &Fast, x: *mut ffi::PyObject) -> Option<f64> {
    // Safety: `x` is a live object (a borrowed item of a list or tuple the
    // caller holds, under the GIL); nothing here runs Python code.
    unsafe {
        let tp = ffi::Py_TYPE(x);
        if tp == &raw mut ffi::PyFloat_Type || tp == np.f64_scalar.as_ptr().cast() {
            // A float, or numpy.float64 (a float subclass), holds its
            // value: reading it cannot fail.
            return Some(ffi::PyFloat_AsDouble(x));
        }
        if tp == &raw mut ffi::PyLong_Type {
            let mut overflow = 0;
            let v = ffi::PyLong_AsLongLongAndOverflow(x, &mut overflow);
            if overflow != 0 || v.unsigned_abs() > 1 << 53 {
                return None;
            }
            return Some(v as f64);
        }
        None
    }
}

/// An item getter of a list or tuple (`PyList_GetItem`, `PyTuple_GetItem`:
/// borrowed references).
type GetItem = unsafe extern "C" fn(*mut ffi::PyObject, ffi::Py_ssize_t) -> *mut ffi::PyObject;

/// `obj`'s length and item getter if it is an exact `list` or `tuple`.
#[inline]
fn sequence(obj: *mut ffi::PyObject) -> Option<(usize, GetItem)> {
    // Safety: `obj` is a live object; its type is checked before the
    // length is asked for.
    unsafe {
        let tp = ffi::Py_TYPE(obj);
        let (len, get): (ffi::Py_ssize_t, GetItem) = if tp == &raw mut ffi::PyList_Type {
            (ffi::PyList_Size(obj), ffi::PyList_GetItem)
        } else if tp == &raw mut ffi::PyTuple_Type {
            (ffi::PyTuple_Size(obj), ffi::PyTuple_GetItem)
        } else {
            return None;
        };
        usize::try_from(len).ok().map(|len| (len, get))
    }
}

/// Item `i` (below the length) of a list or tuple, borrowed.
#[inline]
fn item_at(obj: *mut ffi::PyObject, get: GetItem, i: usize) -> Option<*mut ffi::PyObject> {
    // Safety: `obj` is the list or tuple `get` belongs to, `i` below its
    // length; a failure (which cannot happen) is cleared and refused.
    unsafe {
        let x = get(obj, i as ffi::Py_ssize_t);
        if x.is_null() {
            ffi::PyErr_Clear();
            return None;
        }
        Some(x)
    }
}

/// Reads `out.len()` numbers from `obj`, an exact `list` or `tuple` of that
/// length whose items [`number`] takes; `None` otherwise.
#[inline]
fn numbers(np: &Fast, obj: *mut ffi::PyObject, out: &mut [f64]) -> Option<()> {
    let (len, get) = sequence(obj)?;
    if len != out.len() {
        return None;
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = number(np, item_at(obj, get, i)?)?;
    }
    Some(())
}

/// One item from Python sequences into `v`: an exact `list` or `tuple` of
/// `W` numbers (shape `(W,)`), or of `R` such sequences of `C` numbers
/// (shape `(R, C)`), each number as [`number`] takes it. `false` for
/// anything else (`v` is then unspecified). Nothing here runs Python code,
/// so the sequences cannot change while they are read.
#[inline]
pub(crate) fn read_seq<const W: usize>(
    obj: &Bound<'_, PyAny>,
    item: &[usize],
    v: &mut [f64; W],
) -> bool {
    read_seq_opt(obj, item, v).is_some()
}

/// [`read_seq`], `None` for `false`.
#[inline]
fn read_seq_opt<const W: usize>(
    obj: &Bound<'_, PyAny>,
    item: &[usize],
    v: &mut [f64; W],
) -> Option<()> {
    let np = fast(obj.py())?;
    match *item {
        [w] if w == W => numbers(np, obj.as_ptr(), v)?,
        [r, c] if r * c == W => {
            let p = obj.as_ptr();
            let (len, get) = sequence(p)?;
            if len != r {
                return None;
            }
            for (i, out) in v.chunks_exact_mut(c).enumerate() {
                numbers(np, item_at(p, get, i)?, out)?;
            }
        }
        _ => return None,
    }
    Some(())
}

/// A new C-contiguous float64 numpy array of shape `item` (one or two
/// axes) holding a copy of `data` (`data.len()` must be the shape's
/// product, which the caller checks): one `PyArray_NewFromDescr` with the
/// cached ndarray type and float64 descriptor, then one copy. `None` for
/// another number of axes, or without numpy (the caller then takes the
/// general path).
#[inline]
pub(crate) fn new_array<'py>(
    py: Python<'py>,
    item: &[usize],
    data: &[f64],
) -> Option<PyResult<Bound<'py, PyArrayDyn<f64>>>> {
    let np = fast(py)?;
    if !(1..=2).contains(&item.len()) || item.iter().product::<usize>() != data.len() {
        return None;
    }
    let mut dims: [npyffi::npy_intp; 2] = [0; 2];
    for (d, &w) in dims.iter_mut().zip(item) {
        *d = npyffi::npy_intp::try_from(w).ok()?;
    }
    // Safety: `PyArray_NewFromDescr` steals the descriptor reference given
    // to it (`into_ptr`), also when it fails; with no data pointer it
    // allocates a C-contiguous buffer of `data.len()` float64 values (the
    // descriptor is float64), into which `data` is copied before anything
    // else sees the array.
    unsafe {
        let descr = np.f64_descr.clone_ref(py).into_ptr();
        let ptr = npyffi::PY_ARRAY_API.PyArray_NewFromDescr(
            py,
            np.array_type.as_ptr().cast(),
            descr.cast(),
            item.len() as std::ffi::c_int,
            dims.as_mut_ptr(),
            std::ptr::null_mut(),
            std::ptr::null_mut(),
            0,
            std::ptr::null_mut(),
        );
        let a = match Bound::from_owned_ptr_or_err(py, ptr) {
            Ok(a) => a,
            Err(e) => return Some(Err(e)),
        };
        let dst = (*npyffi::_PyArray_GET_ITEM_DATA(ptr.cast()))
            .data
            .cast::<f64>();
        std::ptr::copy_nonoverlapping(data.as_ptr(), dst, data.len());
        Some(Ok(a.cast_into_unchecked()))
    }
}
