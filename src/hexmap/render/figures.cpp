#include "hexmap/render/figures.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include <vtkActor.h>
#include <vtkActor2D.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataSetSurfaceFilter.h>
#include <vtkDoubleArray.h>
#include <vtkHexahedron.h>
#include <vtkLookupTable.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkWindowToImageFilter.h>

#include "hexmap/algorithms/quality/quality.h"
#include "hexmap/core/errors.h"
#include "hexmap/io/atomic_file.h"

namespace hexmap::render {

namespace {

vtkNew<vtkPolyData> to_polydata(const TriangleSurface& s)
{
    vtkNew<vtkPolyData> pd;
    vtkNew<vtkPoints> pts;
    for (const Vec3& p : s.points)
        pts->InsertNextPoint(p.x(), p.y(), p.z());
    vtkNew<vtkCellArray> tris;
    for (const Tri& t : s.triangles) {
        const vtkIdType ids[3] = {t[0], t[1], t[2]};
        tris->InsertNextCell(3, ids);
    }
    pd->SetPoints(pts);
    pd->SetPolys(tris);
    return pd;
}

vtkNew<vtkUnstructuredGrid> to_grid(const std::vector<Vec3>& points, const std::vector<Hex>& hexes)
{
    vtkNew<vtkUnstructuredGrid> g;
    vtkNew<vtkPoints> pts;
    for (const Vec3& p : points)
        pts->InsertNextPoint(p.x(), p.y(), p.z());
    g->SetPoints(pts);
    for (const Hex& h : hexes) {
        vtkIdType ids[8];
        for (int k = 0; k < 8; ++k)
            ids[k] = h[k];
        g->InsertNextCell(12, 8, ids);
    }
    return g;
}

void write_png(const std::filesystem::path& png, vtkRenderWindow* window)
{
    window->Render();
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(window);
    grab->ReadFrontBufferOff();
    grab->Update();
    io::write_atomically(png, [&](const std::filesystem::path& tmp) {
        vtkNew<vtkPNGWriter> w;
        w->SetFileName(tmp.string().c_str());
        w->SetInputConnection(grab->GetOutputPort());
        w->Write();
        if (w->GetErrorCode() != 0 || !std::filesystem::exists(tmp))
            throw IoError(png.string() + ": cannot write the picture");
    });
}

vtkNew<vtkRenderWindow> window_for(vtkRenderer* ren, const FigureOptions& o)
{
    if (!display_available())
        throw IoError("no display to render on (run under xvfb-run, or skip the figures)");
    vtkNew<vtkRenderWindow> w;
    w->SetOffScreenRendering(1);
    w->SetSize(o.width, o.height);
    w->AddRenderer(ren);
    return w;
}

void title(vtkRenderer* ren, const std::string& text)
{
    vtkNew<vtkTextActor> t;
    t->SetInput(text.c_str());
    t->GetTextProperty()->SetFontSize(22);
    t->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
    // At the top left, clear of the bone, which the camera centres.
    t->GetTextProperty()->SetVerticalJustificationToTop();
    t->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
    t->GetPositionCoordinate()->SetValue(0.02, 0.97);
    ren->AddActor2D(t);
}

void frame(vtkRenderer* ren)
{
    ren->ResetCamera();
    ren->GetActiveCamera()->Elevation(20);
    ren->GetActiveCamera()->Azimuth(30);
    ren->ResetCamera(); // the whole bone in view: its bounding sphere fills the picture's height
}

void colour_bar(vtkRenderer* ren, vtkLookupTable* lut, const char* text)
{
    vtkNew<vtkScalarBarActor> bar;
    bar->SetLookupTable(lut);
    bar->SetTitle(text);
    bar->SetNumberOfLabels(6);
    bar->GetTitleTextProperty()->SetColor(0.1, 0.1, 0.1);
    bar->GetLabelTextProperty()->SetColor(0.1, 0.1, 0.1);
    bar->SetPosition(0.88, 0.1);
    bar->SetWidth(0.1);
    bar->SetHeight(0.8);
    ren->AddActor2D(bar);
}

} // namespace

bool display_available()
{
    const char* d = std::getenv("DISPLAY");
    return d && *d;
}

void render_blocks_on_surface(const std::filesystem::path& png, const TriangleSurface& surface,
                              const BlockStructure& blocks, const FigureOptions& options)
{
    vtkNew<vtkRenderer> ren;
    ren->SetBackground(1, 1, 1);
    auto pd = to_polydata(surface);
    vtkNew<vtkPolyDataMapper> sm;
    sm->SetInputData(pd);
    vtkNew<vtkActor> sa;
    sa->SetMapper(sm);
    sa->GetProperty()->SetColor(0.85, 0.8, 0.7);
    sa->GetProperty()->SetOpacity(0.55); // the blocks lie on the surface: let them show through
    ren->AddActor(sa);

    auto grid = to_grid(blocks.points, blocks.blocks);
    vtkNew<vtkDataSetSurfaceFilter> faces;
    faces->SetInputData(grid);
    vtkNew<vtkPolyDataMapper> fm;
    fm->SetInputConnection(faces->GetOutputPort());
    fm->ScalarVisibilityOff();
    vtkNew<vtkActor> fa;
    fa->SetMapper(fm);
    fa->GetProperty()->SetColor(0.3, 0.5, 0.9);
    fa->GetProperty()->SetOpacity(0.25);
    ren->AddActor(fa);
    // The 12 edges of every block as lines (shared edges drawn twice; harmless).
    vtkNew<vtkPolyData> edges;
    vtkNew<vtkPoints> epts;
    for (const Vec3& p : blocks.points)
        epts->InsertNextPoint(p.x(), p.y(), p.z());
    vtkNew<vtkCellArray> elines;
    for (const Hex& h : blocks.blocks)
        for (const auto& e : hex::edges) {
            const vtkIdType ids[2] = {h[e[0]], h[e[1]]};
            elines->InsertNextCell(2, ids);
        }
    edges->SetPoints(epts);
    edges->SetLines(elines);
    vtkNew<vtkPolyDataMapper> em;
    em->SetInputData(edges);
    em->ScalarVisibilityOff();
    vtkNew<vtkActor> ea;
    ea->SetMapper(em);
    ea->GetProperty()->SetColor(0.05, 0.15, 0.6);
    ea->GetProperty()->SetLineWidth(3.0);
    ren->AddActor(ea);
    title(ren, "target surface and mapped building blocks (" + std::to_string(blocks.blocks.size()) + " blocks)");
    frame(ren);
    auto w = window_for(ren, options);
    write_png(png, w);
}

void render_mesh_quality(const std::filesystem::path& png, const HexMesh& mesh, const FigureOptions& options)
{
    auto grid = to_grid(mesh.points, mesh.elements);
    vtkNew<vtkDoubleArray> sj;
    sj->SetName("scaled_jacobian");
    for (const Hex& h : mesh.elements)
        sj->InsertNextValue(hex_scaled_jacobian(hex::corners_of(mesh.points, h)));
    grid->GetCellData()->SetScalars(sj);
    vtkNew<vtkDataSetSurfaceFilter> faces;
    faces->SetInputData(grid);
    vtkNew<vtkLookupTable> lut;
    lut->SetTableRange(0, 1);
    lut->SetHueRange(0.0, 0.66); // red (poor) to blue (good)
    lut->Build();
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputConnection(faces->GetOutputPort());
    m->SetScalarModeToUseCellData();
    m->SetLookupTable(lut);
    m->SetScalarRange(0, 1);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    a->GetProperty()->EdgeVisibilityOn();
    a->GetProperty()->SetEdgeColor(0.2, 0.2, 0.2);
    vtkNew<vtkRenderer> ren;
    ren->SetBackground(1, 1, 1);
    ren->AddActor(a);
    colour_bar(ren, lut, "scaled Jacobian");
    title(ren, "mesh coloured by scaled Jacobian (" + std::to_string(mesh.elements.size()) + " elements)");
    frame(ren);
    auto w = window_for(ren, options);
    write_png(png, w);
}

void render_mesh_field(const std::filesystem::path& png, const HexMesh& mesh, const std::vector<double>& values,
                       const std::string& heading, const std::string& label, double max_value,
                       const FigureOptions& options)
{
    if (values.size() != mesh.points.size())
        throw InvalidInput("render_mesh_field: one value per node is needed");
    auto grid = to_grid(mesh.points, mesh.elements);
    vtkNew<vtkDoubleArray> v;
    v->SetName("value");
    double largest = 0;
    for (double x : values) {
        v->InsertNextValue(x);
        largest = std::max(largest, x);
    }
    grid->GetPointData()->SetScalars(v);
    const double top = max_value > 0 ? max_value : std::max(largest, 1e-12);
    vtkNew<vtkDataSetSurfaceFilter> faces;
    faces->SetInputData(grid);
    vtkNew<vtkLookupTable> lut;
    lut->SetTableRange(0, top);
    lut->SetHueRange(0.66, 0.0); // blue (low) to red (high)
    lut->Build();
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputConnection(faces->GetOutputPort());
    m->SetScalarModeToUsePointData();
    m->SetLookupTable(lut);
    m->SetScalarRange(0, top);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    vtkNew<vtkRenderer> ren;
    ren->SetBackground(1, 1, 1);
    ren->AddActor(a);
    colour_bar(ren, lut, label.c_str());
    title(ren, heading);
    frame(ren);
    auto w = window_for(ren, options);
    write_png(png, w);
}

void render_surface_distance(const std::filesystem::path& png, const TriangleSurface& surface,
                             const std::vector<double>& distance, double max_mm, const FigureOptions& options)
{
    if (distance.size() != surface.points.size())
        throw InvalidInput("render_surface_distance: one distance per surface vertex is needed");
    auto poly = to_polydata(surface);
    vtkNew<vtkDoubleArray> d;
    d->SetName("distance_to_mesh_mm");
    double largest = 0;
    for (double x : distance) {
        d->InsertNextValue(std::max(x, 0.0));
        largest = std::max(largest, x);
    }
    poly->GetPointData()->SetScalars(d);
    const double top = max_mm > 0 ? max_mm : std::max(largest, 1e-6);
    vtkNew<vtkLookupTable> lut;
    lut->SetTableRange(0, top);
    lut->SetHueRange(0.66, 0.0); // blue (on the mesh) to red (far from it)
    lut->Build();
    vtkNew<vtkPolyDataMapper> m;
    m->SetInputData(poly);
    m->SetScalarModeToUsePointData();
    m->SetLookupTable(lut);
    m->SetScalarRange(0, top);
    vtkNew<vtkActor> a;
    a->SetMapper(m);
    vtkNew<vtkRenderer> ren;
    ren->SetBackground(1, 1, 1);
    ren->AddActor(a);
    colour_bar(ren, lut, "mm to mesh");
    char t[160];
    std::snprintf(t, sizeof t, "bone surface coloured by its distance to the mesh (largest %.2f mm)", largest);
    title(ren, t);
    frame(ren);
    auto w = window_for(ren, options);
    write_png(png, w);
}

void render_histograms(const std::filesystem::path& png, const std::vector<std::string>& names,
                       const std::vector<std::vector<std::size_t>>& histograms, const FigureOptions& options)
{
    vtkNew<vtkRenderer> ren;
    ren->SetBackground(1, 1, 1);
    const double colours[3][3] = {{0.85, 0.3, 0.25}, {0.25, 0.45, 0.85}, {0.3, 0.7, 0.3}};
    size_t peak = 1;
    for (const auto& h : histograms)
        for (size_t c : h)
            peak = std::max(peak, c);
    // Plot area in pixels.
    const double x0 = 90, y0 = 90, x1 = options.width - 40.0, y1 = options.height - 110.0;
    vtkNew<vtkPoints> pts;
    vtkNew<vtkCellArray> quads;
    vtkNew<vtkUnsignedCharArray> col;
    col->SetNumberOfComponents(3);
    const size_t nh = histograms.size();
    for (size_t k = 0; k < nh; ++k) {
        const auto& h = histograms[k];
        const double bw = (x1 - x0) / static_cast<double>(h.size());
        for (size_t i = 0; i < h.size(); ++i) {
            const double left = x0 + bw * static_cast<double>(i) + bw * 0.1 + bw * 0.8 * static_cast<double>(k) / static_cast<double>(nh);
            const double right = left + bw * 0.8 / static_cast<double>(nh);
            const double top = y0 + (y1 - y0) * static_cast<double>(h[i]) / static_cast<double>(peak);
            const vtkIdType base = pts->GetNumberOfPoints();
            pts->InsertNextPoint(left, y0, 0);
            pts->InsertNextPoint(right, y0, 0);
            pts->InsertNextPoint(right, top, 0);
            pts->InsertNextPoint(left, top, 0);
            const vtkIdType ids[4] = {base, base + 1, base + 2, base + 3};
            quads->InsertNextCell(4, ids);
            const unsigned char c[3] = {static_cast<unsigned char>(255 * colours[k % 3][0]),
                                        static_cast<unsigned char>(255 * colours[k % 3][1]),
                                        static_cast<unsigned char>(255 * colours[k % 3][2])};
            col->InsertNextTypedTuple(c);
        }
    }
    // Axes.
    vtkNew<vtkCellArray> lines;
    const vtkIdType a0 = pts->GetNumberOfPoints();
    pts->InsertNextPoint(x0, y0, 0);
    pts->InsertNextPoint(x1, y0, 0);
    pts->InsertNextPoint(x0, y1, 0);
    const vtkIdType l1[2] = {a0, a0 + 1}, l2[2] = {a0, a0 + 2};
    lines->InsertNextCell(2, l1);
    lines->InsertNextCell(2, l2);
    vtkNew<vtkPolyData> pd;
    pd->SetPoints(pts);
    pd->SetPolys(quads);
    pd->GetCellData()->SetScalars(col);
    vtkNew<vtkPolyDataMapper2D> m;
    m->SetInputData(pd);
    m->SetScalarModeToUseCellData();
    vtkNew<vtkActor2D> bars;
    bars->SetMapper(m);
    ren->AddActor2D(bars);
    vtkNew<vtkPolyData> axes;
    axes->SetPoints(pts);
    axes->SetLines(lines);
    vtkNew<vtkPolyDataMapper2D> am;
    am->SetInputData(axes);
    vtkNew<vtkActor2D> aa;
    aa->SetMapper(am);
    aa->GetProperty()->SetColor(0, 0, 0);
    ren->AddActor2D(aa);
    auto label = [&](const std::string& text, double x, double y, int size, const double* rgb) {
        vtkNew<vtkTextActor> t;
        t->SetInput(text.c_str());
        t->GetTextProperty()->SetFontSize(size);
        t->GetTextProperty()->SetColor(rgb[0], rgb[1], rgb[2]);
        t->SetDisplayPosition(static_cast<int>(x), static_cast<int>(y));
        ren->AddActor2D(t);
    };
    const double black[3] = {0.1, 0.1, 0.1};
    for (int i = 0; i <= 4; ++i) {
        const double v = -1.0 + 0.5 * i;
        char buf[16];
        std::snprintf(buf, sizeof buf, "%.1f", v);
        label(buf, x0 + (x1 - x0) * (v + 1) / 2 - 12, y0 - 30, 18, black);
    }
    label("scaled Jacobian", (x0 + x1) / 2 - 70, y0 - 62, 20, black);
    label("elements", 10, y1 + 14, 18, black);
    for (int i = 0; i <= 4; ++i) { // counts along the vertical axis
        const size_t v = peak * static_cast<size_t>(i) / 4;
        label(std::to_string(v), 10, y0 + (y1 - y0) * static_cast<double>(v) / static_cast<double>(peak) - 8, 16, black);
    }
    // The legend over the left of the plot, where scaled Jacobians (below -0.5) are rarest.
    for (size_t k = 0; k < nh; ++k)
        label(names[k], x0 + 30, y1 - 30 - 28.0 * static_cast<double>(k), 22, colours[k % 3]);
    label("scaled Jacobian histogram", (x0 + x1) / 2 - 130, options.height - 40.0, 24, black);
    auto w = window_for(ren, options);
    write_png(png, w);
}

void render_shape_mode(const std::filesystem::path& png, const HexMesh& mesh, const std::vector<Vec3>& displacement,
                       const std::string& name, double factor, const FigureOptions& options)
{
    if (displacement.size() != mesh.points.size())
        throw InvalidInput("render_shape_mode: one displacement per node is needed");
    double largest = 0;
    for (const Vec3& d : displacement)
        largest = std::max(largest, factor * d.norm());
    const double top = std::max(largest, 1e-9);
    vtkNew<vtkLookupTable> lut;
    lut->SetTableRange(0, top);
    lut->SetHueRange(0.66, 0.0); // blue (still) to red (moving most)
    lut->Build();
    const double signs[3] = {-1, 0, 1};
    char sd[32];
    std::snprintf(sd, sizeof sd, "%g", factor);
    const std::string labels[3] = {"mean - " + std::string(sd) + " sd", "mean", "mean + " + std::string(sd) + " sd"};
    double bounds[6] = {1e300, -1e300, 1e300, -1e300, 1e300, -1e300};
    std::vector<vtkSmartPointer<vtkRenderer>> renderers;
    for (int k = 0; k < 3; ++k) {
        std::vector<Vec3> pts(mesh.points.size());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            pts[i] = mesh.points[i] + signs[k] * factor * displacement[i];
            for (int c = 0; c < 3; ++c) {
                bounds[2 * c] = std::min(bounds[2 * c], pts[i][c]);
                bounds[2 * c + 1] = std::max(bounds[2 * c + 1], pts[i][c]);
            }
        }
        auto grid = to_grid(pts, mesh.elements);
        vtkNew<vtkDoubleArray> mag;
        mag->SetName("displacement_mm");
        for (const Vec3& d : displacement)
            mag->InsertNextValue(factor * d.norm());
        grid->GetPointData()->SetScalars(mag);
        vtkNew<vtkDataSetSurfaceFilter> faces;
        faces->SetInputData(grid);
        vtkNew<vtkPolyDataMapper> m;
        m->SetInputConnection(faces->GetOutputPort());
        m->SetScalarModeToUsePointData();
        m->SetLookupTable(lut);
        m->SetScalarRange(0, top);
        vtkNew<vtkActor> a;
        a->SetMapper(m);
        auto ren = vtkSmartPointer<vtkRenderer>::New();
        ren->SetBackground(1, 1, 1);
        // Three bones side by side, the colour bar in a strip of its own at the right.
        ren->SetViewport(0.3 * k, 0, 0.3 * (k + 1), 1);
        ren->AddActor(a);
        title(ren, k == 0 ? name + ": " + labels[k] : labels[k]);
        renderers.push_back(ren);
    }
    // One camera for the three, framing all of them.
    renderers[1]->ResetCamera(bounds);
    renderers[1]->GetActiveCamera()->Elevation(20);
    renderers[1]->GetActiveCamera()->Azimuth(30);
    renderers[1]->ResetCamera(bounds);
    renderers[0]->SetActiveCamera(renderers[1]->GetActiveCamera());
    renderers[2]->SetActiveCamera(renderers[1]->GetActiveCamera());
    vtkNew<vtkScalarBarActor> bar;
    bar->SetLookupTable(lut);
    bar->SetTitle("mm moved");
    bar->SetNumberOfLabels(5);
    bar->GetTitleTextProperty()->SetColor(0.1, 0.1, 0.1);
    bar->GetLabelTextProperty()->SetColor(0.1, 0.1, 0.1);
    bar->SetPosition(0.1, 0.1);
    bar->SetWidth(0.8);
    bar->SetHeight(0.75);
    vtkNew<vtkRenderer> strip;
    strip->SetBackground(1, 1, 1);
    strip->SetViewport(0.9, 0, 1, 1);
    strip->AddActor2D(bar);
    auto w = window_for(renderers[1], options);
    w->AddRenderer(renderers[0]);
    w->AddRenderer(renderers[2]);
    w->AddRenderer(strip);
    write_png(png, w);
}

} // namespace hexmap::render
