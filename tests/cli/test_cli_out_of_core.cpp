// tests/cli/test_cli_out_of_core.cpp: the small version of the out-of-core path of issue 18, through
// the built ibvr-bake (bench/bench_big.sh runs the 8 GiB one): a compressed volume decoded into
// scratch files and bricks in scratch files give the in-memory bake's bytes and leave nothing in the
// scratch directory; a memory-mapped volume (detached raw NRRD) gives the same bytes one process,
// sharded and merged, and under mpirun -np 2 and 3 with every buffer in scratch files; a data file
// shorter than its header says fails the bake with one line and writes nothing.
#include "cli_test_util.h"
#include "test_util.h"

#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/volume.h>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

const char* const kArgs = " --views sphere:7 --size 24x24 --slices 4 --faces 600 --level 3 --threads 1";

int run(const std::string& cmd, const std::string& dir, std::string* err) {
    const std::string err_file = dir + "/err.txt";
    const int rc = test::run(cmd, err_file);
    *err = test::readFileBytes(err_file);
    return rc;
}

size_t count(const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

bool emptyDir(const std::string& dir) { return fs::is_empty(dir); }

// The blob volume as a detached header + raw data file (mapped when read).
std::string writeDetached(const test::Inputs& in, const std::string& name) {
    std::unique_ptr<baker::Volume> v;
    EXPECT_TRUE(baker::loadVolume(in.volume, &v).ok());
    baker::NrrdWriteOptions o;
    o.gzip = false;
    std::string bytes;
    EXPECT_TRUE(baker::encodeNrrd(*v, o, &bytes).ok());
    const size_t end = bytes.find("\n\n");
    EXPECT_NE(end, std::string::npos);
    test::writeFileBytes(in.dir + "/" + name + ".raw", bytes.substr(end + 2));
    const std::string header = in.dir + "/" + name + ".nhdr";
    test::writeFileBytes(header, bytes.substr(0, end + 1) + "data file: " + name + ".raw\n");
    return header;
}

}  // namespace

TEST(CliOutOfCore, ScratchFilesGiveTheInMemoryBytesAndLeaveNothing) {
    const test::Inputs in = test::makeInputs("ooc_scratch");  // blob.nrrd: gzip
    const std::string scratch = in.dir + "/scratch";
    fs::create_directories(scratch);
    const std::string bake = test::toolPath("ibvr-bake") + " bake " + in.volume + " --tf " + in.tf + kArgs;
    std::string err;
    ASSERT_EQ(run(bake + " -o " + in.dir + "/memory.olf", in.dir, &err), 0) << err;
    EXPECT_EQ(count(err, "scratch:"), 0u) << err;
    // Option after the command name; then the environment with the option before it.
    ASSERT_EQ(run(bake + " --scratch-dir " + scratch + " --scratch-memory 0 -o " + in.dir + "/files.olf", in.dir, &err),
              0)
        << err;
    EXPECT_EQ(count(err, "scratch:"), 2u) << "decoded voxels and bricks: " << err;
    EXPECT_EQ(count(err, "in " + scratch), 2u) << err;
    EXPECT_TRUE(emptyDir(scratch));
    EXPECT_TRUE(test::readFileBytes(in.dir + "/files.olf") == test::readFileBytes(in.dir + "/memory.olf"));
    ASSERT_EQ(run("IBVR_SCRATCH_DIR=" + scratch + " IBVR_SCRATCH_MEMORY=0 " + bake + " -o " + in.dir + "/env.olf",
                  in.dir, &err),
              0)
        << err;
    EXPECT_EQ(count(err, "in " + scratch), 2u) << err;
    EXPECT_TRUE(test::readFileBytes(in.dir + "/env.olf") == test::readFileBytes(in.dir + "/memory.olf"));
    EXPECT_TRUE(emptyDir(scratch));
    // A scratch directory that cannot take the files: one line naming it, nothing written.
    ASSERT_EQ(
        run(bake + " --scratch-dir " + in.dir + "/missing --scratch-memory 0 -o " + in.dir + "/no.olf", in.dir, &err),
        1);
    EXPECT_NE(err.find(in.dir + "/missing"), std::string::npos) << err;
    EXPECT_EQ(count(err, "\n"), 1u) << err;
    EXPECT_FALSE(fs::exists(in.dir + "/no.olf"));
}

TEST(CliOutOfCore, MappedVolumeGivesTheSameBytesOneProcessShardedAndUnderMpi) {
    const test::Inputs in = test::makeInputs("ooc_mapped");
    const std::string vol = writeDetached(in, "mapped");
    const std::string scratch = in.dir + "/scratch";
    fs::create_directories(scratch);
    const std::string tool = test::toolPath("ibvr-bake");
    const std::string args = " --tf " + in.tf + kArgs + " --scratch-dir " + scratch + " --scratch-memory 0";
    std::string err;
    ASSERT_EQ(run(tool + " bake " + vol + " --tf " + in.tf + kArgs + " -o " + in.dir + "/one.olf", in.dir, &err), 0)
        << err;
    const std::string one = test::readFileBytes(in.dir + "/one.olf");
    ASSERT_FALSE(one.empty());
    std::string parts;
    for (int k = 0; k < 3; ++k) {
        const std::string p = in.dir + "/p" + std::to_string(k);
        ASSERT_EQ(run(tool + " bake " + vol + args + " --shard " + std::to_string(k) + "/3 -o " + p, in.dir, &err), 0)
            << err;
        EXPECT_EQ(count(err, "scratch:"), 1u) << "bricks only (the volume is mapped): " << err;
        parts = " " + p + parts;
    }
    ASSERT_EQ(run(tool + " merge" + parts + " -o " + in.dir + "/merged.olf", in.dir, &err), 0) << err;
    EXPECT_TRUE(test::readFileBytes(in.dir + "/merged.olf") == one);
    EXPECT_TRUE(emptyDir(scratch));
    if (!test::haveMpi()) GTEST_SKIP() << "ibvr-bake without MPI, or no mpirun: shards and merge only";
    for (int ranks : {2, 3}) {
        const std::string out = in.dir + "/mpi" + std::to_string(ranks) + ".olf";
        const std::string cmd =
            "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=detect_leaks=0:abort_on_error=0 "
            "mpirun --oversubscribe -np " +
            std::to_string(ranks) + " " + tool + " bake " + vol + args + " -o " + out;
        ASSERT_EQ(run(cmd, in.dir, &err), 0) << err;
        EXPECT_TRUE(test::readFileBytes(out) == one) << ranks << " ranks";
        EXPECT_TRUE(emptyDir(scratch));
    }
}

TEST(CliOutOfCore, DataFileShorterThanTheHeaderFailsTheBakeAndWritesNothing) {
    const test::Inputs in = test::makeInputs("ooc_short");
    const std::string vol = writeDetached(in, "short");
    fs::resize_file(in.dir + "/short.raw", 1000);
    std::string err;
    const std::string out = in.dir + "/short.olf";
    ASSERT_EQ(run(test::toolPath("ibvr-bake") + " bake " + vol + " --tf " + in.tf + kArgs + " -o " + out, in.dir, &err),
              1);
    EXPECT_NE(err.find("short.raw"), std::string::npos) << err;
    EXPECT_NE(err.find("size mismatch"), std::string::npos) << err;
    EXPECT_EQ(count(err, "\n"), 1u) << err;
    EXPECT_FALSE(fs::exists(out));
}
