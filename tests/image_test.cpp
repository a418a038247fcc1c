// Reading CT volumes: small images written by VTK's writers with a non-zero origin and spacing
// (and, for NIfTI, a rotated qform/sform), read back; voxel positions in world mm and
// interpolated values against the values written; bad files.
#include <cmath>
#include <fstream>
#include <functional>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkMatrix4x4.h>
#include <vtkMetaImageWriter.h>
#include <vtkNIFTIImageWriter.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkStructuredPointsWriter.h>
#include <vtkXMLImageDataWriter.h>

#include "hexmap/core/errors.h"
#include "hexmap/io/image.h"

namespace {

namespace fs = std::filesystem;
using hexmap::Mat3;
using hexmap::Vec3;
using hexmap::io::read_image;
using hexmap::io::ScalarImage;

constexpr int nx = 5, ny = 4, nz = 3;

/// The value written at voxel (i, j, k): linear, so that trilinear interpolation is exact.
double field(double i, double j, double k) { return 100 + 3 * i + 5 * j + 7 * k; }

vtkNew<vtkImageData> make_image(const Vec3& origin, const Vec3& spacing, int components = 1, int depth = nz)
{
    vtkNew<vtkImageData> img;
    img->SetDimensions(nx, ny, depth);
    img->SetOrigin(origin.x(), origin.y(), origin.z());
    img->SetSpacing(spacing.x(), spacing.y(), spacing.z());
    vtkNew<vtkFloatArray> a;
    a->SetName("hu");
    a->SetNumberOfComponents(components);
    a->SetNumberOfTuples(static_cast<vtkIdType>(nx) * ny * depth);
    for (int k = 0; k < depth; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i)
                for (int c = 0; c < components; ++c)
                    a->SetComponent(i + nx * (j + ny * k), c, static_cast<float>(field(i, j, k)));
    img->GetPointData()->SetScalars(a);
    return img;
}

class ImageTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = fs::temp_directory_path() /
               ("hexmap_image_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                "_" + std::to_string(::getpid()));
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path dir_;
};

/// Checks every voxel's world position against `world(i, j, k)` and the values, at voxel centres
/// and between them.
void expect_geometry(const ScalarImage& img, const std::function<Vec3(double, double, double)>& world)
{
    ASSERT_EQ(img.dims[0], nx);
    ASSERT_EQ(img.dims[1], ny);
    ASSERT_EQ(img.dims[2], nz);
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const Vec3 w = world(i, j, k);
                EXPECT_LT((img.world_of(Vec3(i, j, k)) - w).norm(), 1e-5) << i << " " << j << " " << k;
                bool inside = false;
                EXPECT_NEAR(img.value_at(w, &inside), field(i, j, k), 1e-3);
                EXPECT_TRUE(inside);
            }
    // Between voxel centres the interpolated value is the linear field's.
    for (const Vec3& u : {Vec3(0.5, 0.5, 0.5), Vec3(3.25, 1.75, 1.1), Vec3(4, 3, 2), Vec3(0.1, 2.9, 0.6)}) {
        bool inside = false;
        EXPECT_NEAR(img.value_at(world(u.x(), u.y(), u.z()), &inside), field(u.x(), u.y(), u.z()), 1e-3);
        EXPECT_TRUE(inside);
        EXPECT_LT((img.index_of(world(u.x(), u.y(), u.z())) - u).norm(), 1e-6);
    }
    // Half a voxel beyond the outer centres is still inside (at the nearest centre's value);
    // further out is not.
    bool inside = false;
    EXPECT_NEAR(img.value_at(world(-0.4, 0, 0), &inside), field(0, 0, 0), 1e-3);
    EXPECT_TRUE(inside);
    (void)img.value_at(world(-0.6, 0, 0), &inside);
    EXPECT_FALSE(inside);
    (void)img.value_at(world(2, 2, nz - 0.6), &inside);
    EXPECT_TRUE(inside);
    (void)img.value_at(world(2, 2, nz + 1), &inside);
    EXPECT_FALSE(inside);
}

struct AxisAlignedCase {
    const char* name;
    const char* file;
};

class ImageAxisAligned : public ImageTest, public ::testing::WithParamInterface<AxisAlignedCase> {};

TEST_P(ImageAxisAligned, VoxelsLandAtOriginPlusSpacing)
{
    const Vec3 origin(12.5, -40, 7.25), spacing(0.5, 0.75, 1.25);
    auto img = make_image(origin, spacing);
    const fs::path p = dir_ / GetParam().file;
    const std::string ext = p.extension().string();
    if (ext == ".mha") {
        vtkNew<vtkMetaImageWriter> w;
        w->SetFileName(p.string().c_str());
        w->SetCompression(false);
        w->SetInputData(img);
        w->Write();
    } else if (ext == ".vti") {
        vtkNew<vtkXMLImageDataWriter> w;
        w->SetFileName(p.string().c_str());
        w->SetInputData(img);
        w->Write();
    } else {
        vtkNew<vtkStructuredPointsWriter> w;
        w->SetFileName(p.string().c_str());
        w->SetFileTypeToBinary();
        w->SetInputData(img);
        w->Write();
    }
    ASSERT_TRUE(fs::exists(p));
    const ScalarImage r = read_image(p);
    EXPECT_LT((r.spacing - spacing).norm(), 1e-9);
    EXPECT_LT((r.origin - origin).norm(), 1e-9);
    expect_geometry(r, [&](double i, double j, double k) { return Vec3(origin + spacing.cwiseProduct(Vec3(i, j, k))); });
    const hexmap::BoundingBox b = r.bounds();
    EXPECT_NEAR(b.min.x(), origin.x() - 0.25, 1e-9);
    EXPECT_NEAR(b.max.z(), origin.z() + (nz - 0.5) * spacing.z(), 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Formats, ImageAxisAligned,
                         ::testing::Values(AxisAlignedCase{"metaimage", "ct.mha"}, AxisAlignedCase{"vti", "ct.vti"},
                                           AxisAlignedCase{"legacy_vtk", "ct.vtk"}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

struct NiftiCase {
    const char* name;
    const char* file;
    bool sform; ///< the matrix as sform (else qform)
};

class ImageNifti : public ImageTest, public ::testing::WithParamInterface<NiftiCase> {};

/// A NIfTI file with a rotated, translated qform or sform: voxels land at M (spacing * ijk).
TEST_P(ImageNifti, VoxelsLandWhereTheMatrixPutsThem)
{
    const Vec3 spacing(0.5, 0.75, 1.25);
    auto img = make_image(Vec3::Zero(), spacing);
    // 90 degrees about z, then a translation (RAS, mm).
    const Mat3 rot = Eigen::AngleAxisd(std::acos(-1.0) / 2, Vec3::UnitZ()).toRotationMatrix();
    const Vec3 t(-30, 15.5, 102);
    vtkNew<vtkMatrix4x4> m;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c)
            m->SetElement(r, c, rot(r, c));
        m->SetElement(r, 3, t[r]);
    }
    const fs::path p = dir_ / GetParam().file;
    vtkNew<vtkNIFTIImageWriter> w;
    w->SetFileName(p.string().c_str());
    w->SetInputData(img);
    if (GetParam().sform)
        w->SetSFormMatrix(m);
    else
        w->SetQFormMatrix(m);
    w->Write();
    ASSERT_TRUE(fs::exists(p));
    const ScalarImage r = read_image(p);
    EXPECT_LT((r.spacing - spacing).norm(), 1e-5);
    EXPECT_LT((r.direction - rot).norm(), 1e-5);
    expect_geometry(r, [&](double i, double j, double k) { return Vec3(rot * spacing.cwiseProduct(Vec3(i, j, k)) + t); });
}

INSTANTIATE_TEST_SUITE_P(Matrices, ImageNifti,
                         ::testing::Values(NiftiCase{"qform", "ct.nii", false}, NiftiCase{"sform", "ct.nii", true},
                                           NiftiCase{"qform_gz", "ct.nii.gz", false}),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

/// Whatever goes wrong, the message names the file and says what.
void expect_io_error(const fs::path& p, const std::string& what)
{
    try {
        (void)read_image(p);
        ADD_FAILURE() << p << " was read";
    } catch (const hexmap::IoError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
        EXPECT_NE(msg.find(what), std::string::npos) << msg;
    }
}

TEST_F(ImageTest, BadFilesNameTheFileAndTheProblem)
{
    expect_io_error(dir_ / "missing.mha", "no such file");
    expect_io_error(dir_ / "missing.nii.gz", "no such file");
    for (const char* name : {"junk.mha", "junk.nii", "junk.vti", "junk.vtk", "junk.nrrd"}) {
        std::ofstream(dir_ / name) << "this is not an image\n";
        expect_io_error(dir_ / name, "cannot read");
    }
    std::ofstream(dir_ / "ct.png") << "x";
    expect_io_error(dir_ / "ct.png", "unknown image file extension");
    // A directory without DICOM files.
    fs::create_directories(dir_ / "empty_series");
    expect_io_error(dir_ / "empty_series", "no file in this directory");
    std::ofstream(dir_ / "empty_series" / "IM0001") << "not DICOM";
    expect_io_error(dir_ / "empty_series", "cannot read");

    // One slice is not a volume; two components are not a scalar.
    {
        vtkNew<vtkMetaImageWriter> w;
        auto flat = make_image(Vec3::Zero(), Vec3::Ones(), 1, 1);
        w->SetFileName((dir_ / "flat.mha").string().c_str());
        w->SetInputData(flat);
        w->Write();
        expect_io_error(dir_ / "flat.mha", "not a 3D image");
    }
    {
        vtkNew<vtkXMLImageDataWriter> w;
        auto two = make_image(Vec3::Zero(), Vec3::Ones(), 2);
        w->SetFileName((dir_ / "two.vti").string().c_str());
        w->SetInputData(two);
        w->Write();
        expect_io_error(dir_ / "two.vti", "2 components");
    }
    {
        vtkNew<vtkImageData> none;
        none->SetDimensions(3, 3, 3);
        vtkNew<vtkXMLImageDataWriter> w;
        w->SetFileName((dir_ / "none.vti").string().c_str());
        w->SetInputData(none);
        w->Write();
        expect_io_error(dir_ / "none.vti", "no scalars");
    }
}

} // namespace
