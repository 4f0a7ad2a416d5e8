// baker/cli/command.h: how ibvr-bake's subcommands plug into the CLI. Each cmd_*.cpp defines one
// subcommand with IBVR_BAKE_COMMAND; main.cpp builds the CLI11 app from the registered list, so a
// new subcommand is one new file.
#pragma once

#include <ibvr/formats/status.h>

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace ibvr::cli {

struct Command {
    const char* name;
    const char* summary;
    int order;  // position in --help
    // Adds options to `sub` and returns the action that runs after parsing (exit code).
    std::function<std::function<int()>(CLI::App& sub)> setup;
};

std::vector<Command>& commandRegistry();

struct CommandRegistrar {
    explicit CommandRegistrar(Command c) { commandRegistry().push_back(std::move(c)); }
};

// Prints "ibvr-bake: <message>" on stderr and returns 1 (the contract's one clear line).
int fail(const std::string& message);
// The same for a library error, whose parameter name (Status::param) becomes its flag ("slices"
// -> "--slices"; flagName()).
int fail(const formats::Status& status);
// The command-line flag of a library parameter, or "" when the parameter has none.
const char* flagName(const std::string& param);
// `status`'s message with its parameter's name written as the flag.
std::string flagged(const formats::Status& status);

}  // namespace ibvr::cli

#define IBVR_BAKE_CONCAT2(a, b) a##b
#define IBVR_BAKE_CONCAT(a, b) IBVR_BAKE_CONCAT2(a, b)
#define IBVR_BAKE_COMMAND(...)                                                    \
    static ::ibvr::cli::CommandRegistrar IBVR_BAKE_CONCAT(s_command_, __LINE__) { \
        ::ibvr::cli::Command { __VA_ARGS__ }                                      \
    }
