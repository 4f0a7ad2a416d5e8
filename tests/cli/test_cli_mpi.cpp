// tests/cli/test_cli_mpi.cpp: `mpirun -np N ibvr-bake bake ...` (docs/distributed.md): the bytes of
// the one-process bake for 2 and 3 ranks (more ranks than this machine's cores), over the TCP
// transport too; a rank killed mid-bake fails the job and leaves no asset. Skipped when ibvr-bake
// was built without MPI or mpirun is not installed.
#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <dirent.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;

// mpirun as CI runs it: as root, more ranks than cores allowed. In the sanitizer build the ranks run
// without leak detection: Open MPI unloads its components at MPI_Finalize, and what they still held
// (about 20 kB in 30 blocks per rank, Open MPI 4.1.4) is reported from "<unknown module>", which no
// suppression can name (tests/lsan.supp). ASan's other checks stay on.
std::string mpirun(int ranks, const std::string& extra = "") {
    return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ASAN_OPTIONS=detect_leaks=0:abort_on_error=0 "
           "mpirun --oversubscribe " +
           extra + " -np " + std::to_string(ranks) + " ";
}

const char* const kArgs = " --views sphere:9 --size 24x24 --slices 4 --faces 600 --level 3 --threads 1";

// The pid of the ibvr-bake process that is MPI rank `rank` and writes `out`, or 0.
pid_t findRank(int rank, const std::string& out) {
    DIR* d = ::opendir("/proc");
    if (!d) return 0;
    pid_t found = 0;
    while (dirent* e = ::readdir(d)) {
        const pid_t pid = pid_t(std::atoi(e->d_name));
        if (pid <= 0) continue;
        const std::string base = std::string("/proc/") + e->d_name;
        std::string cmd = test::readFileBytes(base + "/cmdline"), env = test::readFileBytes(base + "/environ");
        if (cmd.find("ibvr-bake") == std::string::npos || cmd.find(out) == std::string::npos) continue;
        if (env.find("OMPI_COMM_WORLD_RANK=" + std::to_string(rank) + '\0') == std::string::npos) continue;
        found = pid;
        break;
    }
    ::closedir(d);
    return found;
}

}  // namespace

TEST(CliMpi, RanksWriteTheOneProcessBytes) {
    if (!test::haveMpi()) GTEST_SKIP() << "ibvr-bake without MPI, or no mpirun";
    const test::Inputs in = test::makeInputs("mpi_bytes");
    const std::string err = in.dir + "/err.txt";
    // Rank 0 builds the proxy and hands it (and, editable, the outer proxy) to the others.
    for (const std::string variant :
         {"", " --editable --clip=0,1,0,0.2 --depth-from-views",
          " --supersample 2 --downsample fit --quantize auto --depth-from-views --fit-around --fit-centres"}) {
        const std::string bake =
            test::toolPath("ibvr-bake") + " bake " + in.volume + " --tf " + in.tf + kArgs + variant;
        ASSERT_EQ(test::run(bake + " -o " + in.dir + "/one.olf", err), 0) << test::readFileBytes(err);
        const std::string one = test::readFileBytes(in.dir + "/one.olf");
        // The summary lines that count every view (the --quantize auto steps, the depth texels
        // moved) say under MPI what the one process says.
        const auto summed = [](const std::string& log) {
            std::string lines;
            for (const std::string key : {"  --quantize auto: ", "  --depth-from-views: "}) {
                const size_t at = log.find(key);
                if (at != std::string::npos) lines += log.substr(at, log.find('\n', at) - at) + "\n";
            }
            return lines;
        };
        const std::string one_summary = summed(test::readFileBytes(err));
        if (!variant.empty() && variant.find("quantize auto") != std::string::npos) {
            EXPECT_NE(one_summary.find("--quantize auto: key views 9 at step"), std::string::npos) << one_summary;
        }
        struct Case {
            int ranks;
            std::string extra;
        } cases[] = {{2, ""}, {3, ""}, {2, "--mca btl tcp,self"}};
        for (const Case& c : cases) {
            const std::string out = in.dir + "/mpi" + std::to_string(c.ranks) + ".olf";
            fs::remove(out);
            ASSERT_EQ(test::run(mpirun(c.ranks, c.extra) + bake + " -o " + out, err), 0) << test::readFileBytes(err);
            EXPECT_TRUE(test::readFileBytes(out) == one) << c.ranks << " ranks " << c.extra << variant;
            EXPECT_EQ(summed(test::readFileBytes(err)), one_summary) << c.ranks << " ranks" << variant;
            // Rank 0 reports how the views were balanced: one count per rank, every view at least once.
            const std::string log = test::readFileBytes(err);
            const std::string key = "views rendered by rank 0.." + std::to_string(c.ranks - 1) + ":";
            const size_t at = log.find(key);
            ASSERT_NE(at, std::string::npos) << log;
            std::istringstream counts(log.substr(at + key.size(), log.find('\n', at) - at - key.size()));
            int sum = 0, n = 0;
            for (int k; counts >> k;) sum += k, ++n;
            EXPECT_EQ(n, c.ranks) << log;
            EXPECT_GE(sum, 9) << log;
            // And how long each rank's stages took: one time per rank; rank 0 builds the proxy.
            for (const std::string what : {"slices", "keyviews", "all stages"}) {
                const std::string tkey = "  " + what + " seconds by rank 0.." + std::to_string(c.ranks - 1) + ":";
                const size_t tat = log.find(tkey);
                ASSERT_NE(tat, std::string::npos) << log;
                std::istringstream times(log.substr(tat + tkey.size(), log.find('\n', tat) - tat - tkey.size()));
                std::vector<double> t;
                for (double x; times >> x;) t.push_back(x);
                ASSERT_EQ(t.size(), size_t(c.ranks)) << log;
                for (double x : t) EXPECT_GE(x, 0.0) << what << ": " << log;
                if (what == "all stages") {
                    EXPECT_GT(t[0], 0.0) << log;
                }
            }
        }
    }
}

TEST(CliMpi, AFailingOrKilledRankFailsTheJobAndWritesNothing) {
    if (!test::haveMpi()) GTEST_SKIP() << "ibvr-bake without MPI, or no mpirun";
    const test::Inputs in = test::makeInputs("mpi_fail");
    const std::string err = in.dir + "/err.txt";
    // Every rank fails at once (no such volume): exit 1, nothing written.
    const std::string missing = in.dir + "/missing.olf";
    EXPECT_NE(test::run(mpirun(2) + test::toolPath("ibvr-bake") + " bake " + in.dir + "/absent.nrrd" + kArgs + " -o " +
                            missing,
                        err),
              0);
    EXPECT_NE(test::readFileBytes(err).find("absent.nrrd"), std::string::npos) << test::readFileBytes(err);
    EXPECT_FALSE(fs::exists(missing));

    // Rank 1 is killed while it bakes: the launcher ends the job, rank 0 never writes.
    const std::string out = in.dir + "/killed.olf";
    const std::string cmd = mpirun(2) + test::toolPath("ibvr-bake") + " bake " + in.volume + " --tf " + in.tf +
                            " --views sphere:2000 --size 128x128 --slices 6 --faces 600 --level 3 --threads 1 -o " +
                            out + " >/dev/null 2>" + err;
    const pid_t job = ::fork();
    if (job == 0) {
        ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    pid_t victim = 0;
    for (int i = 0; i < 200 && !victim; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        victim = findRank(1, out);
    }
    ASSERT_GT(victim, 0) << "rank 1 not found";
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // into its views (the whole bake takes about 8 s)
    ::kill(victim, SIGKILL);
    int status = 0;
    ::waitpid(job, &status, 0);
    EXPECT_FALSE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << test::readFileBytes(err);
    EXPECT_FALSE(fs::exists(out));
    for (const auto& e : fs::directory_iterator(in.dir))
        EXPECT_EQ(e.path().filename().string().find("killed.olf"), std::string::npos) << e.path();
}
