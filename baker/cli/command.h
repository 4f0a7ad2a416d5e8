// baker/cli/command.h: how ibvr-bake's subcommands plug into the CLI. Each cmd_*.cpp defines one
// subcommand with IBVR_BAKE_COMMAND; main.cpp builds the CLI11 app from the registered list, so a
// new subcommand is one new file.
#pragma once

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

} // namespace ibvr::cli

#define IBVR_BAKE_CONCAT2(a, b) a##b
#define IBVR_BAKE_CONCAT(a, b) IBVR_BAKE_CONCAT2(a, b)
#define IBVR_BAKE_COMMAND(...) \
    static ::ibvr::cli::CommandRegistrar IBVR_BAKE_CONCAT(s_command_, __LINE__){::ibvr::cli::Command{__VA_ARGS__}}
