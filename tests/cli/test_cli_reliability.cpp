// tests/cli/test_cli_reliability.cpp: the built ibvr-bake under hostile conditions (issue 7):
//   - SIGINT, SIGTERM and SIGKILL at each stage of `bake`, `slices` and `truth`: the previous output
//     stays byte for byte, or there is none; no temporary file survives SIGINT/SIGTERM (exit
//     128 + signal, one line) and a later run removes the ones SIGKILL left;
//   - --resume of a killed `slices` run and of a killed `bake --keep-slices` run gives the same
//     bytes as an uninterrupted run; a corrupted or truncated kept file is rendered again;
//   - a write past `ulimit -f` (RLIMIT_FSIZE set in the child) for every writer (asset, PNG, PLY,
//     views.json, NRRD, .npy): one line naming the file, exit 1, no partial output.
#include <ibvr/baker/nrrd_write.h>
#include <ibvr/baker/volume.h>
#include <ibvr/formats/asset.h>
#include <ibvr/formats/asset_reader.h>

#include "cli_test_util.h"
#include "test_util.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace ibvr;
using Clock = std::chrono::steady_clock;

using test::Inputs;
using test::makeInputs;

std::vector<std::string> split(const std::string& args) {
    std::vector<std::string> out;
    size_t pos = 0;
    while (pos < args.size()) {
        const size_t sp = args.find(' ', pos);
        const std::string item = args.substr(pos, sp == std::string::npos ? std::string::npos : sp - pos);
        if (!item.empty()) out.push_back(item);
        if (sp == std::string::npos) break;
        pos = sp + 1;
    }
    return out;
}

// ibvr-bake with `args`, stderr to `err_file`; with `fsize_limit` > 0 under RLIMIT_FSIZE (ulimit -f).
pid_t spawn(const std::string& args, const std::string& err_file, rlim_t fsize_limit = 0) {
    std::vector<std::string> words = split(args);
    words.insert(words.begin(), test::toolPath("ibvr-bake"));
    std::vector<char*> argv;
    for (std::string& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
        // Only async-signal-safe calls between fork and exec.
        const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) ::dup2(fd, 2);
        const int null_fd = ::open("/dev/null", O_WRONLY);
        if (null_fd >= 0) ::dup2(null_fd, 1);
        if (fsize_limit > 0) {
            struct rlimit rl = {fsize_limit, fsize_limit};
            ::setrlimit(RLIMIT_FSIZE, &rl);
        }
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    return pid;
}

struct Exit {
    bool exited = false;
    int code = -1;    // exit status when exited
    int signal = 0;   // terminating signal otherwise
    std::string err;  // stderr
};

Exit waitFor(pid_t pid, const std::string& err_file) {
    int status = 0;
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    Exit e;
    e.exited = WIFEXITED(status);
    e.code = e.exited ? WEXITSTATUS(status) : -1;
    e.signal = WIFSIGNALED(status) ? WTERMSIG(status) : 0;
    e.err = test::readFileBytes(err_file);
    return e;
}

Exit run(const std::string& args, const std::string& dir, rlim_t fsize_limit = 0) {
    const std::string err = dir + "/stderr.txt";
    return waitFor(spawn(args, err, fsize_limit), err);
}

// True once the child blocks SIGINT and SIGTERM: ibvr-bake's interrupt thread is installed.
bool handlerInstalled(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("SigBlk:", 0) == 0) {
            const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
            return (mask & (1ull << (SIGINT - 1))) && (mask & (1ull << (SIGTERM - 1)));
        }
    return false;
}

// Waits (up to 60 s) until `ready()` or the child has exited; true when ready() while running.
template <typename F>
bool waitUntil(pid_t pid, F ready) {
    const auto end = Clock::now() + std::chrono::seconds(60);
    while (Clock::now() < end) {
        if (ready()) return true;
        // Peek without reaping: the caller waits for the exit status.
        siginfo_t info{};
        if (::waitid(P_PID, id_t(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) return false;
        std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    return false;
}

size_t countFiles(const std::string& dir, const std::string& ext) {
    size_t n = 0;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return 0;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.path().extension() == ext) ++n;
    return n;
}

// Every file under `dir` (relative name -> bytes), skipping stderr.txt.
std::map<std::string, std::string> tree(const std::string& dir) {
    std::map<std::string, std::string> out;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file() && e.path().filename() != "stderr.txt")
            out[fs::relative(e.path(), dir).string()] = test::readFileBytes(e.path().string());
    return out;
}

std::vector<std::string> temporariesUnder(const std::string& dir) {
    std::vector<std::string> out;
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.path().filename().string().find(".tmp") != std::string::npos) out.push_back(e.path().string());
    return out;
}

std::string joined(const std::vector<std::string>& v) {
    std::string s;
    for (const std::string& x : v) s += x + " ";
    return s;
}

std::string sigName(int sig) { return sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "SIGKILL"; }

// What a signal must leave: for SIGINT/SIGTERM an exit 128 + sig with one "interrupted" line (or a
// normal exit 0 when the run finished first); SIGKILL kills.
void expectSignalExit(const Exit& e, int sig, const std::string& what) {
    SCOPED_TRACE(what);
    if (e.exited && e.code == 0) return;  // finished before the signal arrived
    if (sig == SIGKILL) {
        EXPECT_EQ(e.signal, SIGKILL) << e.err;
        return;
    }
    ASSERT_TRUE(e.exited) << "killed by signal " << e.signal << ": " << e.err;
    EXPECT_EQ(e.code, 128 + sig) << e.err;
    EXPECT_NE(e.err.find("ibvr-bake: interrupted by " + sigName(sig)), std::string::npos) << e.err;
    EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;
}

const char* kSlicesArgs = " --views sphere:40 --size 48x48 --slices 8 --bits 8 --threads 1";
const char* kBakeArgs = " --views sphere:40 --size 48x48 --slices 8 --proxy sphere --threads 1 --level 3";

// ---- --resume ----------------------------------------------------------------------------------

TEST(CliResume, KilledSlicesRunResumesToTheSameBytes) {
    const Inputs in = makeInputs("resume_slices");
    const std::string base = "slices " + in.volume + " --tf " + in.tf + kSlicesArgs;
    const std::string ref = in.dir + "/ref", out = in.dir + "/out";
    Exit e = run(base + " -o " + ref, in.dir);
    ASSERT_EQ(e.code, 0) << e.err;
    const auto want = tree(ref);
    ASSERT_EQ(countFiles(ref + "/progress", ".json"), 40u);

    const std::string err = in.dir + "/killed.txt";
    const pid_t pid = spawn(base + " -o " + out, err);
    const bool mid = waitUntil(pid, [&] { return countFiles(out + "/progress", ".json") >= 5; });
    ::kill(pid, SIGKILL);
    e = waitFor(pid, err);
    ASSERT_TRUE(mid) << "the run ended before 5 views were written: " << e.err;
    ASSERT_EQ(e.signal, SIGKILL);
    ASSERT_FALSE(fs::exists(out + "/views.json"));
    const size_t done = countFiles(out + "/progress", ".json");

    e = run(base + " --resume -o " + out, in.dir);
    ASSERT_EQ(e.code, 0) << e.err;
    std::string kept = "(";  // built in steps: GCC 12 -Wrestrict misfires on "(" + std::string&&
    kept += std::to_string(done);
    kept += " views checked and kept";
    EXPECT_NE(e.err.find(kept), std::string::npos) << e.err;
    EXPECT_TRUE(temporariesUnder(out).empty()) << joined(temporariesUnder(out));
    const auto got = tree(out);
    EXPECT_EQ(got.size(), want.size());
    for (const auto& [name, bytes] : want) {
        auto it = got.find(name);
        ASSERT_NE(it, got.end()) << name;
        EXPECT_TRUE(it->second == bytes) << name << " differs";
    }
}

TEST(CliResume, CorruptedOrStaleKeptFilesAreRenderedAgain) {
    const Inputs in = makeInputs("resume_corrupt");
    const std::string base = "slices " + in.volume + " --tf " + in.tf + kSlicesArgs;
    const std::string ref = in.dir + "/ref", out = in.dir + "/out";
    ASSERT_EQ(run(base + " -o " + ref, in.dir).code, 0);
    ASSERT_EQ(run(base + " -o " + out, in.dir).code, 0);
    const auto want = tree(ref);

    // One changed byte (same size), one truncation, one missing record, one missing slice.
    std::string bytes = test::readFileBytes(out + "/view_0002/slice_003.png");
    ASSERT_GT(bytes.size(), 100u);
    bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x01);
    test::writeFileBytes(out + "/view_0002/slice_003.png", bytes);
    bytes = test::readFileBytes(out + "/view_0005/slice_000.png");
    test::writeFileBytes(out + "/view_0005/slice_000.png", bytes.substr(0, bytes.size() - 7));
    fs::remove(out + "/progress/view_0007.json");
    fs::remove(out + "/view_0009/slice_006.png");

    Exit e = run(base + " --resume -o " + out, in.dir);
    ASSERT_EQ(e.code, 0) << e.err;
    EXPECT_NE(e.err.find("view 2: " + out + "/view_0002/slice_003.png: checksum differs"), std::string::npos) << e.err;
    EXPECT_NE(e.err.find("view 5: "), std::string::npos) << e.err;
    EXPECT_NE(e.err.find("view 9: "), std::string::npos) << e.err;
    EXPECT_NE(e.err.find("(36 views checked and kept, 4 rendered)"), std::string::npos) << e.err;
    EXPECT_TRUE(tree(out) == want);

    // Other parameters: no record is trusted, every view is rendered again.
    e = run("slices " + in.volume + " --tf " + in.tf +
                " --views sphere:40 --size 48x48 --slices 7 --bits 8 --threads 1 --resume -o " + out,
            in.dir);
    ASSERT_EQ(e.code, 0) << e.err;
    EXPECT_NE(e.err.find("(0 views checked and kept, 40 rendered)"), std::string::npos) << e.err;
    EXPECT_NE(e.err.find("recorded by a run with other parameters"), std::string::npos) << e.err;
}

TEST(CliResume, KilledBakeWithKeptSlicesResumesToTheSameAsset) {
    const Inputs in = makeInputs("resume_bake");
    const std::string base = "bake " + in.volume + " --tf " + in.tf + kBakeArgs;
    fs::create_directories(in.dir + "/k1");
    fs::create_directories(in.dir + "/k2");
    Exit e = run(base + " --keep-slices " + in.dir + "/k1 -o " + in.dir + "/a1.olf", in.dir);
    ASSERT_EQ(e.code, 0) << e.err;

    const std::string err = in.dir + "/killed.txt";
    const std::string args = base + " --keep-slices " + in.dir + "/k2 --resume -o " + in.dir + "/a2.olf";
    const pid_t pid = spawn(args, err);
    const bool mid = waitUntil(pid, [&] { return countFiles(in.dir + "/k2/progress", ".json") >= 5; });
    ::kill(pid, SIGKILL);
    e = waitFor(pid, err);
    ASSERT_TRUE(mid) << e.err;
    ASSERT_FALSE(fs::exists(in.dir + "/a2.olf"));
    // A kept slice is damaged while the run is down: that view is rendered again.
    const std::string victim = in.dir + "/k2/view_0001/slice_002.png";  // the layout of `slices`
    std::string bytes = test::readFileBytes(victim);
    ASSERT_FALSE(bytes.empty());
    bytes[bytes.size() / 3] = char(bytes[bytes.size() / 3] ^ 0x10);
    test::writeFileBytes(victim, bytes);

    e = run(args, in.dir);
    ASSERT_EQ(e.code, 0) << e.err;
    EXPECT_NE(e.err.find("kept view 1: " + victim + ": checksum differs"), std::string::npos) << e.err;
    EXPECT_TRUE(test::readFileBytes(in.dir + "/a1.olf") == test::readFileBytes(in.dir + "/a2.olf"));
    EXPECT_TRUE(tree(in.dir + "/k1") == tree(in.dir + "/k2"));
    EXPECT_TRUE(temporariesUnder(in.dir).empty()) << joined(temporariesUnder(in.dir));

    e = run(base + " --resume -o " + in.dir + "/a3.olf", in.dir);
    EXPECT_EQ(e.code, 1);
    EXPECT_NE(e.err.find("--resume: needs --keep-slices"), std::string::npos) << e.err;
}

// ---- Signals -----------------------------------------------------------------------------------

// When in a run the signal is sent.
enum class When { Start, FirstView, LastStage };

struct SignalCase {
    std::string command;  // "bake", "slices", "truth"
    When when;
    int sig;
};

std::string caseName(const SignalCase& c) {
    const char* w = c.when == When::Start ? "start" : c.when == When::FirstView ? "first_view" : "last_stage";
    return c.command + "_" + w + "_" + sigName(c.sig);
}

class CliSignals : public ::testing::TestWithParam<SignalCase> {};

TEST_P(CliSignals, LeavePreviousOutputOrNone) {
    const SignalCase c = GetParam();
    const Inputs in = makeInputs("signal_" + caseName(c));
    const std::string keep = in.dir + "/keep";
    fs::create_directories(keep);
    // `out` is the output; `marker` decides the moment; `previous` says whether an old output exists.
    std::string args, out, marker_dir;
    bool file_output = true;
    if (c.command == "bake") {
        out = in.dir + "/a.olf";
        args = "bake " + in.volume + " --tf " + in.tf + kBakeArgs + " --keep-slices " + keep + " -o " + out;
        marker_dir = keep + "/progress";
    } else if (c.command == "slices") {
        out = in.dir + "/set";
        file_output = false;
        args = "slices " + in.volume + " --tf " + in.tf + kSlicesArgs + " -o " + out;
        marker_dir = out + "/progress";
    } else {
        out = in.dir + "/views";
        file_output = false;
        args = "truth " + in.volume + " --tf " + in.tf + " --views sphere:200 --size 64x64 --threads 1 -o " + out;
        marker_dir = out;
    }
    const std::string previous = "previous output, not to be touched\n";
    if (file_output) test::writeFileBytes(out, previous);

    const std::string err = in.dir + "/signal.txt";
    const pid_t pid = spawn(args, err);
    bool sent_mid_run = false;
    if (c.when == When::Start) {
        sent_mid_run = waitUntil(pid, [&] { return handlerInstalled(pid); });
    } else if (c.when == When::FirstView) {
        sent_mid_run =
            waitUntil(pid, [&] { return countFiles(marker_dir, marker_dir == out ? ".png" : ".json") >= 1; });
    } else {
        // bake: the slices are all kept (views.json), packing and writing remain; slices and
        // truth: the last view's files are being written.
        sent_mid_run = waitUntil(pid, [&] {
            return c.command == "bake" ? fs::exists(keep + "/views.json")
                                       : countFiles(marker_dir, marker_dir == out ? ".png" : ".json") >= 39;
        });
    }
    ::kill(pid, c.sig);
    const Exit e = waitFor(pid, err);
    expectSignalExit(e, c.sig, caseName(c));
    const bool finished = e.exited && e.code == 0;
    if (c.when != When::LastStage) {
        EXPECT_TRUE(sent_mid_run && !finished) << "the run ended first: " << e.err;
    }

    if (finished) {
        if (c.command == "bake") {
            formats::AssetReader r;
            EXPECT_TRUE(r.openFile(out).ok() && r.verify().ok());
        } else {
            EXPECT_TRUE(fs::exists(out + "/views.json"));
        }
        return;
    }
    if (file_output) {
        const std::string now = test::readFileBytes(out);
        if (c.when == When::LastStage && now != previous) {
            // The signal came after the final rename: the output is the complete new asset.
            formats::AssetReader r;
            EXPECT_TRUE(r.openFile(out).ok() && r.verify().ok()) << "the previous output changed";
        } else {
            EXPECT_EQ(now, previous) << "the previous output changed";
        }
    }
    if (c.sig != SIGKILL) {
        // Nothing of this run is left: no new output, no temporary, no kept slices, no records.
        EXPECT_TRUE(temporariesUnder(in.dir).empty()) << joined(temporariesUnder(in.dir));
        if (!file_output) {
            EXPECT_FALSE(fs::exists(out)) << out;
        }
        EXPECT_TRUE(fs::is_empty(keep)) << fs::path(keep) / (tree(keep).empty() ? "" : tree(keep).begin()->first);
        return;
    }
    // SIGKILL: the next run on the same output removes any temporary the killed one left, and
    // completes normally.
    const Exit again = run(args, in.dir);
    ASSERT_EQ(again.code, 0) << again.err;
    EXPECT_TRUE(temporariesUnder(in.dir).empty()) << joined(temporariesUnder(in.dir));
    if (c.command == "bake") {
        formats::AssetReader r;
        EXPECT_TRUE(r.openFile(out).ok() && r.verify().ok());
    }
}

std::vector<SignalCase> signalCases() {
    std::vector<SignalCase> cases;
    for (const char* cmd : {"bake", "slices", "truth"})
        for (When w : {When::Start, When::FirstView, When::LastStage})
            for (int sig : {SIGINT, SIGTERM, SIGKILL}) cases.push_back({cmd, w, sig});
    return cases;
}

INSTANTIATE_TEST_SUITE_P(Stages, CliSignals, ::testing::ValuesIn(signalCases()),
                         [](const ::testing::TestParamInfo<SignalCase>& i) { return caseName(i.param); });

TEST(CliSignals, TruthOneImageKeepsThePreviousFile) {
    const Inputs in = makeInputs("signal_truth_png");
    const std::string out = in.dir + "/t.png";
    const std::string previous = "previous image\n";
    for (int sig : {SIGINT, SIGTERM, SIGKILL}) {
        test::writeFileBytes(out, previous);
        const std::string err = in.dir + "/signal.txt";
        const pid_t pid = spawn("truth " + in.volume + " --tf " + in.tf +
                                    " --eye 0,-5,2 --at 0,0,0 --up 0,0,1 --size 2048x2048 --threads 1 -o " + out,
                                err);
        const bool mid = waitUntil(pid, [&] { return handlerInstalled(pid); });
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // into the render
        ::kill(pid, sig);
        const Exit e = waitFor(pid, err);
        ASSERT_TRUE(mid) << e.err;
        expectSignalExit(e, sig, sigName(sig));
        EXPECT_EQ(test::readFileBytes(out), previous) << sigName(sig);
        if (sig != SIGKILL) {
            EXPECT_TRUE(temporariesUnder(in.dir).empty()) << joined(temporariesUnder(in.dir));
        }
    }
}

// ---- Hostile proxies (issue 16) ------------------------------------------------------------------

// The reproducers of a PLY reader that looped over ~9e18 empty rows: `bake --proxy` must refuse them
// within seconds with one line naming the file and the element, and write no asset.
TEST(CliHostileInput, ProxyWithEmptyElementIsRefusedAtOnce) {
    const Inputs in = makeInputs("hostile_proxy");
    for (const char* file : {"repro_empty_element_hang_ascii.ply", "repro_empty_element_hang_le.ply"}) {
        SCOPED_TRACE(file);
        const std::string proxy = std::string(IBVR_TEST_SOURCE_DIR) + "/corpus/mesh/" + file;
        const std::string out = in.dir + "/a.olf", err = in.dir + "/err.txt";
        const pid_t pid =
            spawn("bake " + in.volume + " --tf " + in.tf +
                      " --views sphere:8 --size 16x16 --slices 4 --threads 1 --proxy " + proxy + " -o " + out,
                  err);
        const auto end = Clock::now() + std::chrono::seconds(20);
        siginfo_t info{};
        while (Clock::now() < end &&
               !(::waitid(P_PID, id_t(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid))
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        const bool ended = info.si_pid == pid;
        if (!ended) ::kill(pid, SIGKILL);
        const Exit e = waitFor(pid, err);
        ASSERT_TRUE(ended) << "still running after 20 s";
        EXPECT_EQ(e.code, 1) << e.err;
        EXPECT_NE(e.err.find(proxy + ": element "), std::string::npos) << e.err;
        EXPECT_NE(e.err.find("no properties"), std::string::npos) << e.err;
        EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;
        EXPECT_FALSE(fs::exists(out));
    }
}

// ---- Full disk (ulimit -f) ---------------------------------------------------------------------

struct DiskCase {
    std::string name, args, out;  // args with OUT for the output path
    rlim_t limit;
};

TEST(CliFullDisk, EveryWriterFailsCleanly) {
    const Inputs in = makeInputs("full_disk");
    const std::string v = in.volume, tf = in.tf;
    const std::string cam = " --eye 0,-5,2 --at 0,0,0 --up 0,0,1 --size 96x96 ";
    const std::vector<DiskCase> cases = {
        {"asset", "bake " + v + " --tf " + tf + kBakeArgs + " -o OUT", "a.olf", 8192},
        {"png", "truth " + v + " --tf " + tf + cam + "--format png16 -o OUT", "t.png", 4096},
        {"npy", "truth " + v + " --tf " + tf + cam + "--format float -o OUT", "t.npy", 4096},
        {"ply", "proxy " + v + " --tf " + tf + " --sphere -o OUT", "p.ply", 1024},
        {"nrrd", "demo-volume --size 32 --raw -o OUT", "d.nrrd", 4096},
        // Small PNGs fit, the view set's views.json (200 cameras) does not.
        {"views.json", "truth " + v + " --tf " + tf + " --views sphere:200 --size 4x4 -o OUT", "views", 8192},
    };
    for (const DiskCase& c : cases) {
        SCOPED_TRACE(c.name);
        const std::string out = in.dir + "/" + c.out;
        std::string args = c.args;
        args.replace(args.find("OUT"), 3, out);
        const bool is_dir = c.name == "views.json";
        const std::string failing = is_dir ? out + "/views.json" : out;
        // Without the limit the command succeeds and its output is larger than the limit.
        Exit e = run(args, in.dir);
        ASSERT_EQ(e.code, 0) << e.err;
        ASSERT_GT(fs::file_size(failing), c.limit);
        std::string previous;
        if (is_dir) {
            fs::remove_all(out);
        } else {
            previous = "the previous " + c.name + "\n";
            test::writeFileBytes(out, previous);
        }
        e = run(args, in.dir, c.limit);
        EXPECT_EQ(e.code, 1) << e.err;
        EXPECT_EQ(e.err.rfind("ibvr-bake: " + failing + ": write failed: File too large", 0), 0u) << e.err;
        EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;
        if (is_dir) {
            EXPECT_FALSE(fs::exists(out)) << "a failed view set leaves nothing";
        } else {
            EXPECT_EQ(test::readFileBytes(out), previous);
        }
        EXPECT_TRUE(temporariesUnder(in.dir).empty()) << joined(temporariesUnder(in.dir));
    }
}

}  // namespace
