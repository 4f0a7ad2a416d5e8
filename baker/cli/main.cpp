// baker/cli/main.cpp: ibvr-bake entry point. Builds the CLI11 app from the registered subcommands
// (see command.h), runs the chosen one, and turns every failure into one line on stderr + exit 1.
#include "command.h"
#include "interrupt.h"

#include <ibvr/baker/scratch.h>
#include <ibvr/formats/file_write.h>

#include <sys/stat.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>

namespace ibvr::cli {

std::vector<Command>& commandRegistry() {
    static std::vector<Command> commands;
    return commands;
}

const char* flagName(const std::string& param) {
    // Library parameter names (the fields of the params structs) and the flags that set them.
    static const struct {
        const char* param;
        const char* flag;
    } kFlags[] = {{"views", "--views"},
                  {"fov_deg", "--fov"},
                  {"size", "--size"},
                  {"clip", "--clip"},
                  {"eye", "--eye"},
                  {"at", "--at"},
                  {"up", "--up"},
                  {"over", "--over"},
                  {"slices", "--slices"},
                  {"keep_slices_dir", "--keep-slices"},
                  {"resume", "--resume"},
                  {"iso", "--iso"},
                  {"faces", "--faces"},
                  {"step", "--step"},
                  {"tf", "--tf"},
                  {"supersample", "--supersample"},
                  {"downsample", "--downsample"},
                  {"colour_step", "--quantize"},
                  {"depth_from_views", "--depth-from-views"},
                  {"fit_around", "--fit-around"},
                  {"fit_centres", "--fit-centres"}};
    for (const auto& f : kFlags)
        if (param == f.param) return f.flag;
    return "";
}

std::string flagged(const formats::Status& s) {
    const char* flag = flagName(s.param);
    if (!*flag) return s.message;
    // The first occurrence of the name as a word: at the start or after a blank or '(', followed by
    // ':', ' ' or ')'.
    const std::string& m = s.message;
    for (size_t at = m.find(s.param); at != std::string::npos; at = m.find(s.param, at + 1)) {
        const size_t end = at + s.param.size();
        const bool starts = at == 0 || m[at - 1] == ' ' || m[at - 1] == '(';
        const bool ends = end == m.size() || m[end] == ':' || m[end] == ' ' || m[end] == ')';
        if (starts && ends) return m.substr(0, at) + flag + m.substr(end);
    }
    return m;
}

int fail(const formats::Status& status) { return fail(flagged(status)); }

int fail(const std::string& message) {
    // A failure caused by an interruption (the halted writes) is the interrupt thread's to report:
    // it removes this run's files and exits 128 + signal; returning would race it to exit(1).
    if (interruptPending()) awaitInterruptExit();
    std::fprintf(stderr, "ibvr-bake: %s\n", message.c_str());
    return 1;
}

}  // namespace ibvr::cli

int main(int argc, char** argv) {
    using namespace ibvr::cli;
    // Past `ulimit -f` a write must fail with EFBIG (a clear error, the temporary file removed), not
    // kill the process with SIGXFSZ and leave the temporary behind.
    std::signal(SIGXFSZ, SIG_IGN);
    // SIGINT / SIGTERM: halt writes, remove what the command registered, one line, exit 128 + sig.
    installInterruptHandler();
#if defined(__GLIBC__)
    // A bake allocates and frees blocks of megabytes view after view (a supersampled view's key
    // view, its fit and refit), which glibc hands back to the system at once, and every page a
    // process touches anew costs a fault, slow on a virtual machine (docs/benchmarks.md, "Faster
    // slices"). Blocks up to the largest threshold glibc takes (32 MiB) come from the heap, and
    // what is freed stays there for the next view.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
    CLI::App app{"ibvr-bake " IBVR_VERSION_STRING
                 ": bakes volumes into opacity light field assets (.olf).\n"
                 "Contract: see README.md (command-line contract). Each subcommand has --help."};
    app.set_version_flag("--version", std::string("ibvr-bake ") + IBVR_VERSION_STRING);
    app.require_subcommand(1);
    // Where data too large for memory goes (ibvr/baker/scratch.h); accepted before or after the
    // subcommand, and from the environment (so a scheduler's job script can set it once).
    std::string scratch_dir;
    uint64_t scratch_memory_mib = ibvr::baker::ScratchOptions{}.memory_limit >> 20;
    app.add_option("--scratch-dir", scratch_dir,
                   "directory for scratch files (decoded compressed volumes, the ray caster's bricks when "
                   "larger than --scratch-memory); default $TMPDIR or /tmp. Files there are unlinked at once: "
                   "nothing is left behind, whatever ends the run")
        ->envname("IBVR_SCRATCH_DIR");
    app.add_option("--scratch-memory", scratch_memory_mib,
                   "MiB: a scratch buffer larger than this is a file in --scratch-dir instead of memory")
        ->envname("IBVR_SCRATCH_MEMORY")
        ->capture_default_str();
    auto commands = commandRegistry();
    std::sort(commands.begin(), commands.end(), [](const Command& a, const Command& b) { return a.order < b.order; });
    std::function<int()> action;
    std::string output;
    for (const Command& c : commands) {
        CLI::App* sub = app.add_subcommand(c.name, c.summary);
        sub->fallthrough();  // --scratch-dir / --scratch-memory after the subcommand
        auto run = c.setup(*sub);
        sub->callback([&action, &output, run, sub] {
            action = run;
            if (const CLI::Option* opt = sub->get_option_no_throw("--output"); opt && opt->count() > 0)
                output = opt->as<std::string>();
        });
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        // One clear line (CLI11's own message) and exit 1, as the contract asks.
        return fail(e.what());
    }
    if (!action) return fail("no subcommand given (see --help)");
    if (scratch_memory_mib > (uint64_t(1) << 40)) return fail("--scratch-memory: at most 2^40 MiB");
    ibvr::baker::setScratchOptions({scratch_dir, scratch_memory_mib << 20});
    ibvr::baker::setScratchReporter(
        [](const std::string& line) { std::fprintf(stderr, "ibvr-bake: %s\n", line.c_str()); });
    // A run killed with SIGKILL can leave writeFileAtomic's temporary ("OUT.tmp-PID-N") behind; the
    // next run on the same output (a file, or a directory and everything under it) removes those
    // whose process is gone.
    if (!output.empty()) {
        ibvr::formats::removeStaleTemporaries(output);
        struct stat st {};
        if (::stat(output.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) ibvr::formats::removeStaleTemporariesUnder(output);
    }
    try {
        const int code = action();
        if (interruptPending()) awaitInterruptExit();
        return code;
    } catch (const std::bad_alloc&) {
        return fail("out of memory");
    } catch (const std::exception& e) {
        return fail(e.what());
    }
}
