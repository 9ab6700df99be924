// forkliftctl gpio show / gpio set: the e-stop, relay, beacon and horn lines on the bench, through
// the same libgpiod class the daemon uses.
#include <array>
#include <chrono>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "forkliftctl/commands.hpp"
#include "hal/linux/gpiod_lines.hpp"

namespace forkliftctl {

namespace {

using forklift::hal::GpioDirection;
using forklift::hal::GpiodLines;
using forklift::hal::GpioLineRequest;
using forklift::hal::GpioLineUrl;

int gpio_show(const std::vector<std::string>& urls) {
  int status = 0;
  for (const std::string& text : urls) {
    auto url = forklift::hal::parse_gpio_line_url(text);
    if (!url) {
      std::cerr << "forkliftctl: error: " << text << ": " << url.error().what << '\n';
      return 2;
    }
    auto info = GpiodLines::inspect(*url);
    if (!info) {
      std::cout << url->to_string() << "  error: " << info.error().what << '\n';
      status = 1;
      continue;
    }
    std::cout << url->to_string() << "  chip=" << info->chip_name << " (" << info->chip_label
              << ")  name=" << (info->name.empty() ? "-" : info->name) << "  "
              << (info->output ? "output" : "input")
              << (info->active_low ? "  active-low" : "  active-high")
              << "  bias=" << forklift::hal::to_string(info->bias);
    if (info->used) {
      // The v1 character device does not let a second process read a held line.
      std::cout << "  used-by=" << (info->consumer.empty() ? "?" : info->consumer) << '\n';
      continue;
    }
    const std::array<GpioLineRequest, 1> req{GpioLineRequest{*url, GpioDirection::kAsIs, false}};
    auto lines = GpiodLines::open(req, "forkliftctl");
    if (!lines) {
      std::cout << "  value=? (" << lines.error().what << ")\n";
      status = 1;
      continue;
    }
    auto value = (*lines)->read(0);
    if (value) {
      std::cout << "  value=" << (*value ? 1 : 0) << '\n';
    } else {
      std::cout << "  value=? (" << value.error().what << ")\n";
      status = 1;
    }
  }
  return status;
}

int gpio_set(const std::string& text, int value, double hold_s) {
  auto url = forklift::hal::parse_gpio_line_url(text);
  if (!url) {
    std::cerr << "forkliftctl: error: " << text << ": " << url.error().what << '\n';
    return 2;
  }
  const std::array<GpioLineRequest, 1> req{
      GpioLineRequest{*url, GpioDirection::kOutput, value != 0}};
  auto lines = GpiodLines::open(req, "forkliftctl");
  if (!lines) {
    std::cerr << "forkliftctl: error: " << url->to_string() << ": " << lines.error().what << '\n';
    return 1;
  }
  std::cout << url->to_string() << "  value=" << value << "  held for " << hold_s << " s\n";
  std::this_thread::sleep_for(std::chrono::duration<double>(hold_s));
  return 0;
}

}  // namespace

void add_gpio_commands(CLI::App& app, CommandRegistry& registry) {
  CLI::App* gpio = command_group(app, "gpio", "GPIO lines (libgpiod): e-stop, relay, lights");

  auto urls = std::make_shared<std::vector<std::string>>();
  auto* show = gpio->add_subcommand("show", "print lines, their owner and state");
  show->add_option("--url", *urls, "CHIP:OFFSET[?active_low=1&bias=pull-up], repeatable")
      ->required();
  registry.on(show, [urls] { return gpio_show(*urls); });

  struct Set {
    std::string url;
    int value = 0;
    double hold_s = 1.0;
  };
  auto s = std::make_shared<Set>();
  auto* set = gpio->add_subcommand(
      "set", "drive an output line (bench test of the relay, beacon, horn), then release it");
  set->add_option("--url", s->url, "CHIP:OFFSET[?active_low=1&drive=open-drain]")->required();
  set->add_option("--value", s->value, "0 or 1 (logical)")->required()->check(CLI::Range(0, 1));
  set->add_option("--hold", s->hold_s, "seconds to hold the value before releasing the line")
      ->check(CLI::Range(0.0, 3600.0));
  registry.on(set, [s] { return gpio_set(s->url, s->value, s->hold_s); });
}

}  // namespace forkliftctl
