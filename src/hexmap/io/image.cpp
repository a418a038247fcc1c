#include "hexmap/io/image.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include <vtkCommand.h>
#include <vtkDICOMImageReader.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkMatrix3x3.h>
#include <vtkMatrix4x4.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkPointData.h>
#include <vtkStructuredPoints.h>
#include <vtkStructuredPointsReader.h>
#include <vtkXMLImageDataReader.h>

#include "hexmap/core/errors.h"
#include "hexmap/io/vtk_messages.h"

namespace hexmap::io {

namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const fs::path& path, const std::string& what) { throw IoError(path.string() + ": " + what); }

/// Runs `reader->Update()` with VTK's messages collected; fails with the first error.
void update(vtkAlgorithm* reader, const fs::path& path)
{
    detail::silence_vtk();
    vtkNew<detail::VtkMessages> obs;
    reader->AddObserver(vtkCommand::ErrorEvent, obs);
    reader->AddObserver(vtkCommand::WarningEvent, obs);
    {
        const detail::ScopedVtkMessages scope(obs);
        reader->Update();
    }
    if (!obs->error.empty())
        fail(path, "cannot read: " + obs->error);
}

bool ends_with(const std::string& s, const std::string& tail)
{
    return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

/// The image's voxels and geometry as VTK has them; `values` rescaled by slope and intercept.
ScalarImage from_vtk(vtkImageData* img, const fs::path& path, double slope = 1, double intercept = 0)
{
    if (img == nullptr)
        fail(path, "the reader produced no image");
    int d[3];
    img->GetDimensions(d);
    if (d[0] < 2 || d[1] < 2 || d[2] < 2)
        fail(path, "not a 3D image: " + std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " +
                       std::to_string(d[2]) + " voxels (at least 2 along each axis are needed)");
    vtkDataArray* s = img->GetPointData() ? img->GetPointData()->GetScalars() : nullptr;
    if (s == nullptr && img->GetPointData() && img->GetPointData()->GetNumberOfArrays() == 1)
        s = img->GetPointData()->GetArray(0);
    if (s == nullptr)
        fail(path, "the image has no scalars");
    if (s->GetNumberOfComponents() != 1)
        fail(path, "the image has " + std::to_string(s->GetNumberOfComponents()) +
                       " components per voxel, one (a scalar such as HU) is needed");
    ScalarImage r;
    r.dims = {d[0], d[1], d[2]};
    const vtkIdType n = static_cast<vtkIdType>(d[0]) * d[1] * d[2];
    if (s->GetNumberOfTuples() != n)
        fail(path, "the image has " + std::to_string(s->GetNumberOfTuples()) + " values for " + std::to_string(n) +
                       " voxels");
    double sp[3], o[3];
    img->GetSpacing(sp);
    img->GetOrigin(o);
    r.origin = Vec3(o[0], o[1], o[2]);
    if (vtkMatrix3x3* m = img->GetDirectionMatrix())
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b)
                r.direction(a, b) = m->GetElement(a, b);
    for (int a = 0; a < 3; ++a) {
        if (!std::isfinite(sp[a]) || sp[a] == 0)
            fail(path, "voxel spacing " + std::to_string(sp[a]) + " along axis " + std::to_string(a) +
                           " (a finite non-zero spacing is needed)");
        // A negative spacing is a flipped axis.
        r.spacing[a] = std::abs(sp[a]);
        if (sp[a] < 0)
            r.direction.col(a) = -r.direction.col(a);
    }
    if (!r.origin.allFinite() || !r.direction.allFinite() || std::abs(r.direction.determinant()) < 1e-9)
        fail(path, "the image's origin or direction is unusable");
    r.values.resize(static_cast<std::size_t>(n));
    for (vtkIdType i = 0; i < n; ++i) {
        const double v = s->GetComponent(i, 0) * slope + intercept;
        r.values[static_cast<std::size_t>(i)] = static_cast<float>(v);
    }
    return r;
}

/// Puts NIfTI's sform (or qform) into the image's geometry: VTK's matrix maps the VTK data
/// coordinates (origin + spacing * index) to RAS world coordinates.
void apply_nifti_matrix(ScalarImage& img, vtkMatrix4x4* m)
{
    Mat3 a;
    Vec3 t;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
            a(r, c) = m->GetElement(r, c);
        t[r] = m->GetElement(r, 3);
    }
    // The voxel axes in world mm; an sform may scale or shear them, so spacing and direction are
    // the lengths and unit vectors of these columns.
    const Mat3 axes = a * img.direction * img.spacing.asDiagonal();
    img.origin = a * img.origin + t;
    for (int c = 0; c < 3; ++c) {
        img.spacing[c] = axes.col(c).norm();
        img.direction.col(c) = axes.col(c) / img.spacing[c];
    }
}

ScalarImage read_nifti(const fs::path& path)
{
    vtkNew<vtkNIFTIImageReader> reader;
    reader->SetFileName(path.string().c_str());
    update(reader, path);
    double slope = reader->GetRescaleSlope(), intercept = reader->GetRescaleIntercept();
    if (!std::isfinite(slope) || slope == 0 || !std::isfinite(intercept)) {
        slope = 1; // scl_slope 0 means "not scaled" in NIfTI
        intercept = 0;
    }
    ScalarImage img = from_vtk(reader->GetOutput(), path, slope, intercept);
    if (vtkMatrix4x4* m = reader->GetSFormMatrix())
        apply_nifti_matrix(img, m);
    else if (vtkMatrix4x4* q = reader->GetQFormMatrix())
        apply_nifti_matrix(img, q);
    if (!img.origin.allFinite() || !img.spacing.allFinite() || (img.spacing.array() <= 0).any())
        fail(path, "the NIfTI sform/qform is unusable");
    return img;
}

ScalarImage read_dicom(const fs::path& dir)
{
    std::error_code ec;
    bool any_file = false;
    for (const fs::directory_entry& f : fs::directory_iterator(dir, ec))
        any_file = any_file || f.is_regular_file(ec);
    if (!any_file)
        fail(dir, "no file in this directory (a DICOM series directory is expected)");
    vtkNew<vtkDICOMImageReader> reader;
    reader->SetDirectoryName(dir.string().c_str());
    update(reader, dir);
    vtkImageData* out = reader->GetOutput();
    if (out == nullptr || out->GetNumberOfPoints() == 0)
        fail(dir, "no DICOM image found in this directory");
    const float* iop = reader->GetImageOrientationPatient();
    const Vec3 row(iop[0], iop[1], iop[2]), col(iop[3], iop[4], iop[5]);
    if ((row - Vec3::UnitX()).norm() > 1e-4 || (col - Vec3::UnitY()).norm() > 1e-4)
        fail(dir, "the DICOM series is oblique (ImageOrientationPatient " + std::to_string(iop[0]) + " " +
                      std::to_string(iop[1]) + " " + std::to_string(iop[2]) + " / " + std::to_string(iop[3]) +
                      " " + std::to_string(iop[4]) + " " + std::to_string(iop[5]) +
                      "): convert it to NIfTI or NRRD (dcm2niix, 3D Slicer) first");
    double slope = reader->GetRescaleSlope(), intercept = reader->GetRescaleOffset();
    if (!std::isfinite(slope) || slope == 0 || !std::isfinite(intercept)) {
        slope = 1;
        intercept = 0;
    }
    ScalarImage img = from_vtk(out, dir, slope, intercept);
    // vtkDICOMImageReader stores the last row of each slice first; the origin it reports is
    // ImagePositionPatient, the centre of the first row's first pixel.
    img.origin.y() += (img.dims[1] - 1) * img.spacing.y() * img.direction(1, 1);
    img.direction.col(1) = -img.direction.col(1);
    return img;
}

} // namespace

Vec3 ScalarImage::index_of(const Vec3& p) const
{
    return (direction * spacing.asDiagonal()).inverse() * (p - origin);
}

double ScalarImage::value_at(const Vec3& p, bool* inside) const
{
    const Vec3 u = index_of(p);
    bool in = true;
    int i0[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
        const double lo = -0.5, hi = dims[a] - 0.5;
        if (!(u[a] >= lo && u[a] <= hi))
            in = false;
        const double c = std::clamp(std::isfinite(u[a]) ? u[a] : 0.0, 0.0, double(dims[a] - 1));
        i0[a] = std::min(static_cast<int>(std::floor(c)), dims[a] - 2);
        f[a] = c - i0[a];
    }
    if (inside)
        *inside = in;
    double v = 0;
    for (int k = 0; k < 2; ++k)
        for (int j = 0; j < 2; ++j)
            for (int i = 0; i < 2; ++i) {
                const double w = (i ? f[0] : 1 - f[0]) * (j ? f[1] : 1 - f[1]) * (k ? f[2] : 1 - f[2]);
                if (w != 0)
                    v += w * at(i0[0] + i, i0[1] + j, i0[2] + k);
            }
    return v;
}

BoundingBox ScalarImage::bounds() const
{
    BoundingBox b;
    for (int c = 0; c < 8; ++c)
        b.extend(world_of(Vec3(c & 1 ? dims[0] - 0.5 : -0.5, c & 2 ? dims[1] - 0.5 : -0.5, c & 4 ? dims[2] - 0.5 : -0.5)));
    return b;
}

ScalarImage read_image(const fs::path& path)
{
    std::error_code ec;
    if (fs::is_directory(path, ec))
        return read_dicom(path);
    if (!fs::exists(path, ec))
        fail(path, "cannot open: no such file");
    std::string name = path.filename().string();
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ends_with(name, ".nii") || ends_with(name, ".nii.gz"))
        return read_nifti(path);
    if (ends_with(name, ".mha") || ends_with(name, ".mhd")) {
        vtkNew<vtkMetaImageReader> reader;
        reader->SetFileName(path.string().c_str());
        if (reader->CanReadFile(path.string().c_str()) == 0)
            fail(path, "cannot read: not a MetaImage file");
        update(reader, path);
        return from_vtk(reader->GetOutput(), path);
    }
    if (ends_with(name, ".nrrd") || ends_with(name, ".nhdr")) {
        vtkNew<vtkNrrdReader> reader;
        reader->SetFileName(path.string().c_str());
        if (reader->CanReadFile(path.string().c_str()) == 0)
            fail(path, "cannot read: not a NRRD file");
        update(reader, path);
        return from_vtk(reader->GetOutput(), path);
    }
    if (ends_with(name, ".vti")) {
        vtkNew<vtkXMLImageDataReader> reader;
        reader->SetFileName(path.string().c_str());
        update(reader, path);
        return from_vtk(reader->GetOutput(), path);
    }
    if (ends_with(name, ".vtk")) {
        vtkNew<vtkStructuredPointsReader> reader;
        reader->SetFileName(path.string().c_str());
        detail::silence_vtk();
        if (reader->IsFileStructuredPoints() == 0)
            fail(path, "cannot read: not a legacy VTK structured points file");
        update(reader, path);
        return from_vtk(reader->GetOutput(), path);
    }
    fail(path, "unknown image file extension (expected .nii, .nii.gz, .mha, .mhd, .nrrd, .nhdr, .vti, .vtk "
               "or a DICOM directory)");
}

} // namespace hexmap::io
