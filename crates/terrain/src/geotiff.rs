//! GeoTIFF elevation maps in, georeferenced rasters out.
//!
//! [`read`] decodes a single-band GeoTIFF with the pure-Rust `tiff` crate: 8- to 64-bit integer or 32- and
//! 64-bit float samples, in strips or tiles, uncompressed or LZW, Deflate or PackBits compressed (with or
//! without a predictor). Where the cells are comes from the GeoTIFF tags: `ModelPixelScaleTag` with
//! `ModelTiepointTag`, or a `ModelTransformationTag` without rotation; what the coordinates are from the
//! GeoKeys (model type geographic or projected, the EPSG code, the projected linear unit and the vertical
//! unit); no-data from GDAL's `GDAL_NODATA` tag. Elevations in feet (VerticalUnitsGeoKey 9002 or 9003) are
//! converted to metres; `PixelIsPoint` rasters are shifted by half a cell, as GDAL does, so that the grid's
//! corner is the corner of its first cell.
//!
//! [`write_bands`] writes `f32` bands over a grid's georeferencing (uncompressed, one strip per row, the
//! same tags and GeoKeys), which GIS tools such as QGIS open over the source map: the planner's
//! `policy.tif`.
//!
//! ```
//! use terrain::{Crs, Grid, geotiff};
//!
//! let dir = std::env::temp_dir().join(format!("geotiff-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let path = dir.join("bump.tif");
//! // A 2 x 3 map of 10 m cells in UTM zone 17N, its south-west corner at (500000, 4000000).
//! let grid = Grid::new(2, 3, 10.0, vec![Some(1.0), Some(2.0), None, Some(4.0), Some(5.0), Some(6.0)])?
//!     .with_corner(500_000.0, 4_000_000.0)
//!     .with_crs(Crs::Projected { epsg: Some(32617), metres_per_unit: 1.0 });
//! let values: Vec<f32> = grid.values().iter().map(|v| v.map_or(f32::NAN, |v| v as f32)).collect();
//! geotiff::write_bands(&path, &grid, &[("elevation", &values)])?;
//! let back = geotiff::read(&path)?;
//! assert_eq!(back, grid);
//! assert_eq!(back.cell_metres(), (10.0, 10.0));
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::Cursor;
use std::path::Path;

use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;

use crate::{Crs, Error, Grid};

/// The largest GeoTIFF file [`read`] reads: 2 GiB. Larger files are refused before reading.
pub const MAX_GEOTIFF_BYTES: u64 = 2 << 30;

/// The most cells (`width * height`) a GeoTIFF may declare: [`Grid::MAX_ASC_CELLS`], the planner's limit on
/// grid sizes. Larger images are refused before their samples are decoded.
pub const MAX_GEOTIFF_CELLS: usize = Grid::MAX_ASC_CELLS;

/// Whether `head`, a file's first four bytes, is a TIFF header (`II*\0` little-endian or `MM\0*` big-endian;
/// BigTIFF's version 43 too).
pub fn is_tiff(head: &[u8; 4]) -> bool {
    matches!(head, [b'I', b'I', 42 | 43, 0] | [b'M', b'M', 0, 42 | 43])
}

// GeoKey ids (GeoTIFF 1.1, section 7) and the values this reader understands.
const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
const PROJ_LINEAR_UNITS: u16 = 3076;
const VERTICAL_UNITS: u16 = 4099;
const MODEL_PROJECTED: u16 = 1;
const MODEL_GEOGRAPHIC: u16 = 2;
const RASTER_PIXEL_IS_POINT: u16 = 2;
const USER_DEFINED: u16 = 32767;

/// Metres per unit of an EPSG linear unit code: metre, foot, US survey foot.
fn metres_per_unit(code: u16) -> Option<f64> {
    match code {
        9001 => Some(1.0),
        9002 => Some(0.3048),
        9003 => Some(1200.0 / 3937.0),
        _ => None,
    }
}

/// Reads a GeoTIFF elevation map. See the [module documentation](self) for what is read.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, is not a regular file or is larger than [`MAX_GEOTIFF_BYTES`];
/// [`Error::GeoTiff`] naming the file and what is wrong: not a TIFF, a compression this reader does not
/// decode (JPEG, CCITT and others), more than one band, an image of more than [`MAX_GEOTIFF_CELLS`] cells
/// (refused before decoding), no geotransform, a rotated or south-up one, a geocentric model, a linear or
/// vertical unit other than metre and foot, a NaN or infinite elevation that is not the declared no-data.
pub fn read(path: &Path) -> Result<Grid, Error> {
    let file = path.display().to_string();
    let bytes = lcmdp::files::read_bounded(path, MAX_GEOTIFF_BYTES)
        .map_err(|source| Error::Io { file: file.clone(), source })?;
    decode(&bytes).map_err(|msg| Error::GeoTiff { file, msg })
}

/// The message of a `tiff` crate error, lowercased at the start to match the planner's style.
fn tiff_msg(e: tiff::TiffError) -> String {
    let m = e.to_string();
    let mut c = m.chars();
    c.next().map_or(m.clone(), |f| f.to_lowercase().chain(c).collect())
}

fn decode(bytes: &[u8]) -> Result<Grid, String> {
    if bytes.len() < 4 || !is_tiff(&[bytes[0], bytes[1], bytes[2], bytes[3]]) {
        return Err("not a TIFF file (it does not start with II*\\0 or MM\\0*)".into());
    }
    let mut limits = Limits::default();
    // One band of at most MAX_GEOTIFF_CELLS samples of at most 8 bytes; tags up to 16 MiB (tile offsets).
    limits.decoding_buffer_size = MAX_GEOTIFF_CELLS * 8;
    limits.ifd_value_size = 16 << 20;
    let mut d = Decoder::new(Cursor::new(bytes)).map_err(|e| format!("not a readable TIFF: {}", tiff_msg(e)))?;
    d = d.with_limits(limits);
    let (width, height) = d.dimensions().map_err(|e| format!("no image size: {}", tiff_msg(e)))?;
    let (ncols, nrows) = (width as usize, height as usize);
    if ncols == 0 || nrows == 0 {
        return Err(format!("the image is {width} x {height} pixels; expected at least one row and column"));
    }
    if (ncols as u128) * (nrows as u128) > MAX_GEOTIFF_CELLS as u128 {
        return Err(format!(
            "the image is {width} x {height} pixels, more than the limit of {MAX_GEOTIFF_CELLS} cells"
        ));
    }
    let compression = d.find_tag_unsigned::<u16>(Tag::Compression).map_err(tiff_msg)?.unwrap_or(1);
    let compression_name = match compression {
        1 => None,
        5 | 8 | 32946 | 32773 => None,
        2..=4 => Some("CCITT fax"),
        6 | 7 => Some("JPEG"),
        34887 => Some("LERC"),
        50000 => Some("Zstandard"),
        34925 => Some("LZMA"),
        50001 => Some("WebP"),
        _ => Some("unknown"),
    };
    if let Some(name) = compression_name {
        return Err(format!(
            "compression {compression} ({name}) is not supported; expected none, LZW, Deflate or PackBits \
             (gdal_translate -co COMPRESS=DEFLATE rewrites it)"
        ));
    }
    let samples = d.find_tag_unsigned::<u16>(Tag::SamplesPerPixel).map_err(tiff_msg)?.unwrap_or(1);
    if samples != 1 {
        return Err(format!("the image has {samples} bands (samples per pixel); expected one band of elevations"));
    }
    let (x0, y0, sx, sy) = geotransform(&mut d)?;
    let keys = geokeys(&mut d)?;
    let key = |id: u16| keys.iter().find(|k| k.0 == id).map(|k| k.1);
    let crs = match key(GT_MODEL_TYPE) {
        None => Crs::Unknown,
        Some(MODEL_GEOGRAPHIC) => {
            Crs::Geographic { epsg: key(GEOGRAPHIC_TYPE).filter(|&c| c != USER_DEFINED && c != 0) }
        }
        Some(MODEL_PROJECTED) => {
            let unit = key(PROJ_LINEAR_UNITS).unwrap_or(9001);
            let m = metres_per_unit(unit).ok_or_else(|| {
                format!("ProjLinearUnitsGeoKey is {unit}; expected 9001 (metre), 9002 (foot) or 9003 (US survey foot)")
            })?;
            Crs::Projected { epsg: key(PROJECTED_CS_TYPE).filter(|&c| c != USER_DEFINED && c != 0), metres_per_unit: m }
        }
        Some(t) => {
            return Err(format!(
                "GTModelTypeGeoKey is {t}; expected 1 (projected) or 2 (geographic), geocentric maps are not supported"
            ));
        }
    };
    let vertical = match key(VERTICAL_UNITS) {
        None => 1.0,
        Some(u) => metres_per_unit(u).ok_or_else(|| {
            format!("VerticalUnitsGeoKey is {u}; expected 9001 (metre), 9002 (foot) or 9003 (US survey foot)")
        })?,
    };
    // PixelIsPoint: the tiepoint is the first cell's centre (GDAL shifts it by half a cell, so do we).
    let (x0, y0) =
        if key(GT_RASTER_TYPE) == Some(RASTER_PIXEL_IS_POINT) { (x0 - 0.5 * sx, y0 + 0.5 * sy) } else { (x0, y0) };
    let nodata = match d.find_tag(Tag::GdalNodata).map_err(tiff_msg)? {
        None => None,
        Some(v) => {
            let text = v.into_string().map_err(|e| format!("GDAL_NODATA: {}", tiff_msg(e)))?;
            let t = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(t.parse::<f64>().map_err(|_| format!("GDAL_NODATA is '{t}'; expected a number"))?)
        }
    };
    let image = d.read_image().map_err(|e| format!("cannot decode the samples: {}", tiff_msg(e)))?;
    let raw: Vec<f64> = match image {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
    };
    if raw.len() != nrows * ncols {
        return Err(format!("decoded {} samples for {width} x {height} pixels", raw.len()));
    }
    let mut values = Vec::with_capacity(raw.len());
    for (i, &v) in raw.iter().enumerate() {
        let is_nodata = nodata.is_some_and(|n| v == n || (n.is_nan() && v.is_nan()));
        if is_nodata {
            values.push(None);
        } else if !v.is_finite() {
            return Err(format!(
                "the elevation at row {}, column {} is {v}; expected a number (declare GDAL_NODATA{} to mark \
                 such cells as no data)",
                i / ncols,
                i % ncols,
                if v.is_nan() { " nan" } else { "" }
            ));
        } else {
            values.push(Some(v * vertical));
        }
    }
    let mut grid = Grid::new(nrows, ncols, sx, values).map_err(|e| e.to_string())?;
    grid = grid.with_cell_height(sy).map_err(|e| e.to_string())?.with_corner(x0, y0 - nrows as f64 * sy).with_crs(crs);
    Ok(grid)
}

/// The top-left corner and cell sizes: `(x0, y0, sx, sy)`, `sy > 0` the height of a row (y decreases).
fn geotransform<R: std::io::Read + std::io::Seek>(d: &mut Decoder<R>) -> Result<(f64, f64, f64, f64), String> {
    let scale = d.find_tag(Tag::ModelPixelScaleTag).map_err(tiff_msg)?;
    let tie = d.find_tag(Tag::ModelTiepointTag).map_err(tiff_msg)?;
    let matrix = d.find_tag(Tag::ModelTransformationTag).map_err(tiff_msg)?;
    let doubles =
        |v: tiff::decoder::ifd::Value, name: &str| v.into_f64_vec().map_err(|e| format!("{name}: {}", tiff_msg(e)));
    let (x0, y0, sx, sy) = match (scale, tie, matrix) {
        (Some(scale), Some(tie), _) => {
            let s = doubles(scale, "ModelPixelScaleTag")?;
            let t = doubles(tie, "ModelTiepointTag")?;
            if s.len() < 2 {
                return Err(format!("ModelPixelScaleTag has {} values; expected 3 (sx, sy, sz)", s.len()));
            }
            if t.len() < 6 {
                return Err(format!("ModelTiepointTag has {} values; expected 6 (i, j, k, x, y, z)", t.len()));
            }
            if t.len() > 6 {
                return Err(format!(
                    "ModelTiepointTag has {} tiepoints; only one (an affine georeference) is supported",
                    t.len() / 6
                ));
            }
            // Raster point (i, j) sits at model point (x, y).
            (t[3] - t[0] * s[0], t[4] + t[1] * s[1], s[0], s[1])
        }
        (None, None, Some(m)) => {
            let m = doubles(m, "ModelTransformationTag")?;
            if m.len() != 16 {
                return Err(format!("ModelTransformationTag has {} values; expected 16 (a 4 x 4 matrix)", m.len()));
            }
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err("the ModelTransformationTag rotates or shears the raster; only north-up rasters are \
                            supported (gdalwarp resamples it north-up)"
                    .into());
            }
            (m[3], m[7], m[0], -m[5])
        }
        (Some(_), None, _) => return Err("ModelPixelScaleTag without ModelTiepointTag: no geotransform".into()),
        (None, Some(_), _) => return Err("ModelTiepointTag without ModelPixelScaleTag: no geotransform".into()),
        (None, None, None) => {
            return Err("no geotransform (ModelPixelScaleTag and ModelTiepointTag, or ModelTransformationTag): \
                        a GeoTIFF must say where its cells are"
                .into());
        }
    };
    if !(sx.is_finite() && sx > 0.0) {
        return Err(format!("the cell width is {sx}; expected a positive number"));
    }
    if !(sy.is_finite() && sy > 0.0) {
        return Err(format!(
            "the cell height is {sy}; expected a positive number (row 0 north; south-up rasters are not supported)"
        ));
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(format!("the raster's corner is ({x0}, {y0}); expected finite coordinates"));
    }
    Ok((x0, y0, sx, sy))
}

/// The GeoKeys with a SHORT value stored in the directory itself: `(key, value)`.
fn geokeys<R: std::io::Read + std::io::Seek>(d: &mut Decoder<R>) -> Result<Vec<(u16, u16)>, String> {
    let Some(dir) = d.find_tag(Tag::GeoKeyDirectoryTag).map_err(tiff_msg)? else { return Ok(Vec::new()) };
    let dir = dir.into_u16_vec().map_err(|e| format!("GeoKeyDirectoryTag: {}", tiff_msg(e)))?;
    if dir.len() < 4 || dir[0] != 1 {
        return Err("GeoKeyDirectoryTag: expected a header 1, revision, minor, count".into());
    }
    let count = dir[3] as usize;
    if dir.len() < 4 + 4 * count {
        return Err(format!("GeoKeyDirectoryTag declares {count} keys but holds {}", (dir.len() - 4) / 4));
    }
    Ok(dir[4..4 + 4 * count].chunks_exact(4).filter(|k| k[1] == 0 && k[2] == 1).map(|k| (k[0], k[3])).collect())
}

/// Writes `bands` (each `grid.nrows() * grid.ncols()` values, row-major, row 0 north) as one GeoTIFF of `f32`
/// samples over `grid`'s georeferencing: ModelPixelScale and ModelTiepoint tags, GeoKeys for its [`Crs`]
/// (none for [`Crs::Unknown`]), each band's name as its GDAL description, and NaN as GDAL_NODATA.
/// Little-endian, uncompressed, interleaved (one strip per row).
///
/// # Errors
/// [`Error::GeoTiff`] if there is no band, a band has the wrong length or the file would
/// exceed 4 GiB (classic TIFF); [`Error::Io`] if the file cannot be written.
pub fn write_bands(path: &Path, grid: &Grid, bands: &[(&str, &[f32])]) -> Result<(), Error> {
    let file = path.display().to_string();
    let bytes = encode(grid, bands).map_err(|msg| Error::GeoTiff { file: file.clone(), msg })?;
    std::fs::write(path, bytes).map_err(|source| Error::Io { file, source })
}

/// A TIFF field: tag, type (3 SHORT, 4 LONG, 2 ASCII, 12 DOUBLE), count and little-endian value bytes.
struct Field {
    tag: u16,
    kind: u16,
    count: u32,
    data: Vec<u8>,
}

fn shorts(tag: u16, v: &[u16]) -> Field {
    Field { tag, kind: 3, count: v.len() as u32, data: v.iter().flat_map(|x| x.to_le_bytes()).collect() }
}
fn longs(tag: u16, v: &[u32]) -> Field {
    Field { tag, kind: 4, count: v.len() as u32, data: v.iter().flat_map(|x| x.to_le_bytes()).collect() }
}
fn doubles(tag: u16, v: &[f64]) -> Field {
    Field { tag, kind: 12, count: v.len() as u32, data: v.iter().flat_map(|x| x.to_le_bytes()).collect() }
}
fn ascii(tag: u16, s: &str) -> Field {
    let mut data = s.as_bytes().to_vec();
    data.push(0);
    Field { tag, kind: 2, count: data.len() as u32, data }
}

fn encode(grid: &Grid, bands: &[(&str, &[f32])]) -> Result<Vec<u8>, String> {
    let (nrows, ncols) = (grid.nrows(), grid.ncols());
    let n = bands.len();
    if n == 0 || n > u16::MAX as usize {
        return Err(format!("{n} bands; expected 1 to 65535"));
    }
    if let Some((name, b)) = bands.iter().find(|(_, b)| b.len() != nrows * ncols) {
        return Err(format!("band '{name}' has {} values for {nrows} x {ncols} cells", b.len()));
    }
    let row_bytes = ncols as u64 * n as u64 * 4;
    let pixels = row_bytes * nrows as u64;
    if pixels + 64 * (nrows as u64 + 1024) > u32::MAX as u64 {
        return Err(format!("{pixels} bytes of samples, more than classic TIFF's 4 GiB"));
    }
    // Layout: header (8 bytes), the samples (one strip per row), then the IFD and its out-of-line values.
    let mut out = Vec::with_capacity(pixels as usize + 4096 + 8 * nrows);
    out.extend_from_slice(b"II*\0");
    out.extend_from_slice(&0u32.to_le_bytes()); // IFD offset, patched below.
    for r in 0..nrows {
        for c in 0..ncols {
            for (_, b) in bands {
                out.extend_from_slice(&b[r * ncols + c].to_le_bytes());
            }
        }
    }
    let offsets: Vec<u32> = (0..nrows as u64).map(|r| (8 + r * row_bytes) as u32).collect();
    let counts = vec![row_bytes as u32; nrows];
    let top = grid.yll() + nrows as f64 * grid.cellsize_y();
    let mut fields = vec![
        longs(256, &[ncols as u32]),
        longs(257, &[nrows as u32]),
        shorts(258, &vec![32; n]),
        shorts(259, &[1]),
        shorts(262, &[1]),
        longs(273, &offsets),
        shorts(277, &[n as u16]),
        longs(278, &[1]),
        longs(279, &counts),
        shorts(284, &[1]),
    ];
    if n > 1 {
        fields.push(shorts(338, &vec![0; n - 1]));
    }
    fields.push(shorts(339, &vec![3; n]));
    fields.push(doubles(33550, &[grid.cellsize(), grid.cellsize_y(), 0.0]));
    fields.push(doubles(33922, &[0.0, 0.0, 0.0, grid.xll(), top, 0.0]));
    let mut keys: Vec<[u16; 4]> = vec![[GT_RASTER_TYPE, 0, 1, 1]];
    match grid.crs() {
        Crs::Unknown => {}
        Crs::Geographic { epsg } => {
            keys.push([GT_MODEL_TYPE, 0, 1, MODEL_GEOGRAPHIC]);
            keys.push([GEOGRAPHIC_TYPE, 0, 1, epsg.unwrap_or(USER_DEFINED)]);
        }
        Crs::Projected { epsg, metres_per_unit: m } => {
            keys.push([GT_MODEL_TYPE, 0, 1, MODEL_PROJECTED]);
            keys.push([PROJECTED_CS_TYPE, 0, 1, epsg.unwrap_or(USER_DEFINED)]);
            let unit = [9001u16, 9002, 9003].into_iter().find(|&u| metres_per_unit(u) == Some(m));
            if let Some(u) = unit {
                keys.push([PROJ_LINEAR_UNITS, 0, 1, u]);
            }
        }
    }
    keys.sort_by_key(|k| k[0]);
    let mut dir = vec![1u16, 1, 0, keys.len() as u16];
    dir.extend(keys.iter().flatten());
    fields.push(shorts(34735, &dir));
    let mut meta = String::from("<GDALMetadata>");
    for (k, (name, _)) in bands.iter().enumerate() {
        let name = name.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
        meta.push_str(&format!("<Item name=\"DESCRIPTION\" sample=\"{k}\" role=\"description\">{name}</Item>"));
    }
    meta.push_str("</GDALMetadata>");
    fields.push(ascii(42112, &meta));
    fields.push(ascii(42113, "nan"));
    // The IFD, word-aligned, then the values that do not fit in four bytes.
    if out.len() % 2 == 1 {
        out.push(0);
    }
    let ifd = out.len();
    out[4..8].copy_from_slice(&(ifd as u32).to_le_bytes());
    let mut extra = ifd + 2 + 12 * fields.len() + 4;
    let mut tail = Vec::new();
    out.extend_from_slice(&(fields.len() as u16).to_le_bytes());
    for f in &fields {
        out.extend_from_slice(&f.tag.to_le_bytes());
        out.extend_from_slice(&f.kind.to_le_bytes());
        out.extend_from_slice(&f.count.to_le_bytes());
        if f.data.len() <= 4 {
            let mut v = f.data.clone();
            v.resize(4, 0);
            out.extend_from_slice(&v);
        } else {
            out.extend_from_slice(&(extra as u32).to_le_bytes());
            tail.extend_from_slice(&f.data);
            extra += f.data.len();
            if extra % 2 == 1 {
                tail.push(0);
                extra += 1;
            }
        }
    }
    out.extend_from_slice(&0u32.to_le_bytes()); // No next IFD.
    out.extend_from_slice(&tail);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jacksboro(ext: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../configs/maps/jacksboro_fault_dem.{ext}"))
    }

    /// The shipped GeoTIFF was written by GDAL (scripts/asc_to_geotiff.py: int16, 256 x 256 Deflate tiles with
    /// the horizontal predictor) from the shipped .asc: it reads back to the same cells, and to the .asc's
    /// corner and cell size (GDAL stores the north-western corner, 36.732916666666654 = 36.44625 + 344 x
    /// 0.0008333333333333, so the south edge comes back to within rounding).
    #[test]
    fn gdal_written_jacksboro_equals_the_ascii_grid() {
        let tif = read(&jacksboro("tif")).unwrap();
        let asc = Grid::read_asc(&jacksboro("asc")).unwrap();
        assert_eq!((tif.nrows(), tif.ncols()), (344, 403));
        assert_eq!(tif.values(), asc.values());
        assert_eq!((tif.cellsize(), tif.cellsize_y()), (0.0008333333333333, 0.0008333333333333));
        assert_eq!(tif.xll(), -84.41375);
        assert!((tif.yll() - 36.44625).abs() < 1e-12, "{}", tif.yll());
        assert_eq!(tif.crs(), Crs::Geographic { epsg: Some(4326) });
        assert!(tif.is_geographic());
        let (a, b) = (tif.cell_metres(), asc.cell_metres());
        assert!((a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
        assert_eq!(Grid::read(&jacksboro("tif")).unwrap(), tif);
        assert_eq!(Grid::read(&jacksboro("asc")).unwrap(), asc);
    }

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("terrain-geotiff-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn bands_round_trip_with_their_georeference() {
        // 3 rows x 4 columns of 2.5 x 1.5 foot cells in a user-defined projection.
        let grid = Grid::new(3, 4, 2.5, vec![Some(0.0); 12])
            .unwrap()
            .with_cell_height(1.5)
            .unwrap()
            .with_corner(1000.0, 2000.0)
            .with_crs(Crs::Projected { epsg: None, metres_per_unit: 0.3048 });
        let a: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        let b: Vec<f32> = (0..12).map(|i| if i == 5 { f32::NAN } else { -(i as f32) }).collect();
        let path = tmp("two.tif");
        write_bands(&path, &grid, &[("a", &a), ("b <&>", &b)]).unwrap();
        // The `tiff` crate decodes our file: 2 interleaved f32 samples per pixel.
        let bytes = std::fs::read(&path).unwrap();
        let mut d = Decoder::new(Cursor::new(&bytes)).unwrap();
        assert_eq!(d.dimensions().unwrap(), (4, 3));
        let DecodingResult::F32(v) = d.read_image().unwrap() else { panic!("f32 samples") };
        for i in 0..12 {
            assert_eq!(v[2 * i], a[i]);
            assert!(v[2 * i + 1] == b[i] || (i == 5 && v[2 * i + 1].is_nan()));
        }
        assert_eq!(d.get_tag_f64_vec(Tag::ModelPixelScaleTag).unwrap(), [2.5, 1.5, 0.0]);
        // The north-western corner: y = 2000 + 3 x 1.5.
        assert_eq!(d.get_tag_f64_vec(Tag::ModelTiepointTag).unwrap(), [0.0, 0.0, 0.0, 1000.0, 2004.5, 0.0]);
        let meta = d.get_tag_ascii_string(Tag::Unknown(42112)).unwrap();
        assert!(meta.contains(r#"sample="1" role="description">b &lt;&amp;&gt;</Item>"#), "{meta}");
        // Our reader refuses two bands, and reads a one-band file back with its CRS and feet.
        assert!(read(&path).unwrap_err().to_string().contains("2 bands"));
        write_bands(&path, &grid, &[("a", &a)]).unwrap();
        let back = read(&path).unwrap();
        assert_eq!((back.xll(), back.yll(), back.cellsize(), back.cellsize_y()), (1000.0, 2000.0, 2.5, 1.5));
        assert_eq!(back.crs(), grid.crs());
        assert_eq!(back.cell_metres(), (2.5 * 0.3048, 1.5 * 0.3048));
        assert_eq!(back.get(1, 1), Some(2.5));
    }

    #[test]
    fn pixel_is_point_and_vertical_feet() {
        // One band of 2 x 2 pixels; the tiepoint (10, 20) is the first cell's centre (PixelIsPoint), cells 2
        // wide and high, so the corner is (9, 21) at the top and (9, 17) at the bottom; elevations in feet.
        let grid = Grid::new(2, 2, 2.0, vec![Some(1.0), Some(2.0), Some(3.0), Some(4.0)]).unwrap();
        let mut bytes = encode(&grid, &[("e", &[10.0, 20.0, 30.0, 40.0])]).unwrap();
        // Patch the GeoKeys written for Crs::Unknown (GTRasterTypeGeoKey = PixelIsArea) and the tiepoint.
        let keys: Vec<u8> = [1u16, 1, 0, 1, GT_RASTER_TYPE, 0, 1, 1].iter().flat_map(|k| k.to_le_bytes()).collect();
        let at = bytes.windows(keys.len()).position(|w| w == keys.as_slice()).unwrap();
        let new: Vec<u8> =
            [1u16, 1, 0, 1, GT_RASTER_TYPE, 0, 1, RASTER_PIXEL_IS_POINT].iter().flat_map(|k| k.to_le_bytes()).collect();
        bytes[at..at + new.len()].copy_from_slice(&new);
        let tie: Vec<u8> = [0.0f64, 0.0, 0.0, 0.0, 4.0, 0.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        let at = bytes.windows(tie.len()).position(|w| w == tie.as_slice()).unwrap();
        let new: Vec<u8> = [0.0f64, 0.0, 0.0, 10.0, 20.0, 0.0].iter().flat_map(|x| x.to_le_bytes()).collect();
        bytes[at..at + new.len()].copy_from_slice(&new);
        let g = decode(&bytes).unwrap();
        assert_eq!((g.xll(), g.yll()), (9.0, 17.0));
        assert_eq!(g.values(), [Some(10.0), Some(20.0), Some(30.0), Some(40.0)]);
        assert_eq!(g.crs(), Crs::Unknown);
    }
}
