//! HDF5 dimension scales (the HDF5 "DS" convention netCDF-4 is built on), written as the
//! attributes the convention defines, so that h5py's `dims`, h5netcdf and xarray read a run
//! file's axes as coordinates: `/t`, `/x` (and `/y`) are scales, and every field dataset lists
//! the scales of its dimensions.
//!
//! The convention: a scale carries `CLASS = "DIMENSION_SCALE"` (a fixed-length,
//! null-terminated string), `NAME`, and `REFERENCE_LIST`, a list of (dataset, dimension)
//! pairs of the datasets attached to it; an attached dataset carries `DIMENSION_LIST`, one
//! variable-length list of scale references per dimension.

use hdf5::types::VarLenArray;
use hdf5::{H5Type, Location, ObjectReference1};
use std::ffi::CString;

/// One `REFERENCE_LIST` entry: a dataset attached to the scale, at dimension `dimension`.
#[derive(H5Type, Clone, Copy)]
#[repr(C)]
struct DimensionReference {
    dataset: ObjectReference1,
    dimension: i32,
}

/// Writes a fixed-length null-terminated string attribute (hdf5-metno writes fixed-length
/// strings null-padded, which the convention's readers refuse).
fn write_class(loc: &Location, name: &str, value: &str) -> hdf5::Result<()> {
    use hdf5_sys::{h5a, h5p::H5P_DEFAULT, h5s, h5t};
    let cname = CString::new(name).map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    let cvalue = CString::new(value).map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    let bytes = cvalue.as_bytes_with_nul();
    let c_s1 = *hdf5::globals::H5T_C_S1;
    delete_attr(loc, name)?;
    hdf5::sync::sync(|| unsafe {
        let tid = h5t::H5Tcopy(c_s1);
        let ok = tid >= 0
            && h5t::H5Tset_size(tid, bytes.len()) >= 0
            && h5t::H5Tset_strpad(tid, h5t::H5T_str_t::H5T_STR_NULLTERM) >= 0;
        let sid = h5s::H5Screate(h5s::H5S_class_t::H5S_SCALAR);
        let aid = if ok && sid >= 0 {
            h5a::H5Acreate2(loc.id(), cname.as_ptr(), tid, sid, H5P_DEFAULT, H5P_DEFAULT)
        } else {
            -1
        };
        let written = aid >= 0 && h5a::H5Awrite(aid, tid, bytes.as_ptr().cast()) >= 0;
        if aid >= 0 {
            h5a::H5Aclose(aid);
        }
        if sid >= 0 {
            h5s::H5Sclose(sid);
        }
        if tid >= 0 {
            h5t::H5Tclose(tid);
        }
        if written {
            Ok(())
        } else {
            Err(hdf5::Error::from(
                format!("writing the {name} attribute failed").as_str(),
            ))
        }
    })
}

/// Deletes attribute `name` of `loc` if it is there (hdf5-metno has no call for it).
fn delete_attr(loc: &Location, name: &str) -> hdf5::Result<()> {
    use hdf5_sys::h5a;
    let cname = CString::new(name).map_err(|e| hdf5::Error::from(e.to_string().as_str()))?;
    let deleted = hdf5::sync::sync(|| unsafe {
        h5a::H5Aexists(loc.id(), cname.as_ptr()) <= 0
            || h5a::H5Adelete(loc.id(), cname.as_ptr()) >= 0
    });
    if deleted {
        Ok(())
    } else {
        Err(hdf5::Error::from(
            format!("deleting the {name} attribute failed").as_str(),
        ))
    }
}

/// Replaces attribute `name` of `loc` by `values` (shape: their count).
fn replace_attr<T: H5Type>(loc: &Location, name: &str, values: &[T]) -> hdf5::Result<()> {
    delete_attr(loc, name)?;
    loc.new_attr::<T>()
        .shape(values.len())
        .create(name)?
        .write_raw(values)
}

/// Makes the datasets `scales` (paths in `file`, e.g. `/t`, `/x`) dimension scales named by
/// their last path component, and attaches them to `attached`: each dataset path with the
/// scale of every one of its dimensions, in order. Scales and datasets must exist; the
/// attributes are rewritten whole, so a second call with more datasets supersedes the first.
pub(crate) fn attach(
    file: &hdf5::File,
    scales: &[&str],
    attached: &[(String, Vec<&str>)],
) -> hdf5::Result<()> {
    for s in scales {
        let ds = file.dataset(s)?;
        write_class(&ds, "CLASS", "DIMENSION_SCALE")?;
        write_class(&ds, "NAME", s.rsplit('/').next().unwrap_or(s))?;
        let mut refs = vec![];
        for (path, dims) in attached {
            for (d, _) in dims.iter().enumerate().filter(|(_, name)| *name == s) {
                refs.push(DimensionReference {
                    dataset: file.reference::<ObjectReference1>(path)?,
                    dimension: i32::try_from(d).unwrap_or(i32::MAX),
                });
            }
        }
        replace_attr(&ds, "REFERENCE_LIST", &refs)?;
    }
    for (path, dims) in attached {
        let ds = file.dataset(path)?;
        let lists = dims
            .iter()
            .map(|s| {
                Ok(VarLenArray::from_slice(&[
                    file.reference::<ObjectReference1>(s)?
                ]))
            })
            .collect::<hdf5::Result<Vec<_>>>()?;
        replace_attr(&ds, "DIMENSION_LIST", &lists)?;
    }
    Ok(())
}
