// The workflow layer: manifests.
#include <fstream>

#include <unistd.h>

#include <gtest/gtest.h>

#include "cli_runner.h"
#include "hexmap/core/errors.h"
#include "hexmap/workflow/manifest.h"
#include "hexmap/workflow/report.h"

namespace hexmap {
namespace {

namespace fs = std::filesystem;
using workflow::read_manifest;

class ManifestTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        dir_ = test::fresh_test_dir("hexmap_manifest");
    }
    void TearDown() override { fs::remove_all(dir_); }
    fs::path write(const std::string& text) const
    {
        const fs::path p = dir_ / "m.csv";
        std::ofstream(p) << text;
        return p;
    }
    fs::path dir_;
};

// When a run falls short, the hint about topology: genera that differ are named (with the
// elements in air when known); with the same or unknown genus, only a mesh with at least 0.1%
// of its elements in air gets one.
TEST(TopologyHint, names_differing_genera_and_air_filled_meshes)
{
    SurfaceFidelity none;
    SurfaceFidelity air;
    air.elements_outside = 50;
    air.outside_places = {{Vec3(1, 2, 3), 0.75}};
    struct Case {
        const char* name;
        int template_genus, target_genus;
        const SurfaceFidelity* fidelity;
        std::size_t elements;
        std::vector<std::string> says; // empty: no hint
    };
    const Case cases[] = {
        {"same_genus_no_air", 3, 3, &none, 40000, {}},
        {"unknown_genus", -1, 2, &none, 40000, {}},
        {"differing_genus", 3, 2, nullptr, 0, {"genus 2 and the template's 3", "a bone of genus 2 fits it"}},
        {"differing_genus_with_air", 3, 4, &air, 40000, {"genus 4", "50 element(s) lie outside", "(1.0, 2.0, 3.0)"}},
        {"same_genus_much_air", 3, 3, &air, 40000, {"50 element(s) lie outside", "0.75 mm", "bridge"}},
        {"same_genus_little_air", 3, 3, &air, 60000, {}}, // 50 < 0.1% of 60000
    };
    for (const Case& c : cases) {
        const std::string h = workflow::topology_hint(c.template_genus, c.target_genus, c.fidelity, c.elements);
        if (c.says.empty()) {
            EXPECT_TRUE(h.empty()) << c.name << ": " << h;
        }
        for (const std::string& part : c.says)
            EXPECT_NE(h.find(part), std::string::npos) << c.name << ": " << h;
    }
}

TEST_F(ManifestTest, ReadsColumnsInAnyOrderWithCommentsQuotesAndRelativePaths)
{
    const fs::path m = write("# a cohort\nsurface,Subject,side,options\n"
                             "bones/a.stl,A,right,\n\n"
                             "/abs/b.stl,B-2,left,\"--elements 2000  --no-figures\"\n"
                             "c.stl,c.3,,\n");
    workflow::ManifestOptions o;
    o.template_side = "right";
    const auto r = read_manifest(m, o);
    ASSERT_EQ(r.subjects.size(), 3u);
    EXPECT_EQ(r.subjects[0].subject, "A");
    EXPECT_EQ(r.subjects[0].surface, dir_ / "bones/a.stl");
    EXPECT_EQ(r.subjects[0].mirror_axis, -1); // same side as the template
    EXPECT_EQ(r.subjects[1].surface, fs::path("/abs/b.stl"));
    EXPECT_EQ(r.subjects[1].mirror_axis, 0); // the other side: mirrored in x
    EXPECT_EQ(r.subjects[1].options, (std::vector<std::string>{"--elements", "2000", "--no-figures"}));
    EXPECT_EQ(r.subjects[1].line, 5);
    EXPECT_EQ(r.subjects[2].side, "");
    EXPECT_EQ(r.subjects[2].mirror_axis, -1);
}

// Spreadsheets save "CSV UTF-8" with a byte-order mark before the header, and CRLF line ends.
TEST_F(ManifestTest, ReadsASpreadsheetsByteOrderMarkAndLineEnds)
{
    const auto r = read_manifest(write("\xEF\xBB\xBFsubject,surface\r\nA,a.stl\r\n"));
    ASSERT_EQ(r.subjects.size(), 1u);
    EXPECT_EQ(r.subjects[0].subject, "A");
    EXPECT_EQ(r.subjects[0].surface, dir_ / "a.stl");
}

TEST_F(ManifestTest, ACtColumnGivesEachSubjectsCt)
{
    const auto r = read_manifest(write("subject,surface,ct\nA,a.stl,scans/a.nii.gz\nB,b.stl,\nC,c.stl,/abs/c.mha\n"), {});
    ASSERT_EQ(r.subjects.size(), 3u);
    EXPECT_EQ(r.subjects[0].ct, dir_ / "scans/a.nii.gz");
    EXPECT_TRUE(r.subjects[1].ct.empty());
    EXPECT_EQ(r.subjects[2].ct, fs::path("/abs/c.mha"));
}

TEST_F(ManifestTest, AnExplicitMirrorAxisWins)
{
    workflow::ManifestOptions o;
    o.template_side = "right";
    o.side_mirror_axis = 2;
    const auto r = read_manifest(write("subject,surface,side,mirror\nL,l.stl,left,\nR,r.stl,right,y\nN,n.stl,left,none\n"), o);
    EXPECT_EQ(r.subjects[0].mirror_axis, 2);
    EXPECT_EQ(r.subjects[1].mirror_axis, 1);
    EXPECT_EQ(r.subjects[2].mirror_axis, -1);
}

TEST_F(ManifestTest, BadManifestsNameTheFileLineAndProblem)
{
    struct Case {
        const char* name;
        const char* text;
        const char* words;
    };
    const Case cases[] = {
        {"empty", "# nothing\n", "empty manifest"},
        {"no_surface_column", "subject,side\nA,left\n", "subject and surface"},
        {"unknown_column", "subject,surface,weight\nA,a.stl,3\n", "unknown column 'weight'"},
        {"repeated_subject", "subject,surface\nA,a.stl\nA,b.stl\n", "m.csv:3: subject 'A' appears twice"},
        {"slash_in_subject", "subject,surface\na/b,a.stl\n", "only letters"},
        {"no_surface", "subject,surface\nA,\n", "has no surface"},
        {"bad_side", "subject,surface,side\nA,a.stl,up\n", "must be left or right"},
        {"side_without_template_side", "subject,surface,side\nA,a.stl,left\n", "--template-side"},
        {"bad_mirror", "subject,surface,mirror\nA,a.stl,w\n", "must be x, y or z"},
        {"too_many_fields", "subject,surface\nA,a.stl,x\n", "3 fields"},
        {"open_quote", "subject,surface\n\"A,a.stl\n", "quote is not closed"},
        {"no_subject", "subject,surface\n", "lists no subject"},
    };
    for (const Case& c : cases) {
        try {
            read_manifest(write(c.text));
            ADD_FAILURE() << c.name << ": accepted";
        } catch (const InvalidInput& e) {
            EXPECT_NE(std::string(e.what()).find(c.words), std::string::npos) << c.name << ": " << e.what();
            EXPECT_NE(std::string(e.what()).find("m.csv"), std::string::npos) << c.name << ": " << e.what();
        }
    }
    EXPECT_THROW(read_manifest(dir_ / "absent.csv"), IoError);
}

} // namespace
} // namespace hexmap
