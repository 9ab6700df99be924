#include "sim/sim_hokuyo.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "hokuyo/scip_decoder.hpp"
#include "sim/scip_encoder.hpp"

namespace forklift::sim {
namespace {

using hokuyo::RangeCode;
using hokuyo::Scan;

// Every step 1 m except the first three (1234, 5432, 23 mm) and step 540 (1234 mm, intensity
// 5432): the values of the reference page's golden vectors.
void golden_source(double /*stamp*/, std::uint64_t /*index*/, Scan& s) {
  s.first_step = 0;
  s.count = 1081;
  s.time_increment_s = 0.025 / 1440;
  for (std::size_t i = 0; i < s.count; ++i) {
    s.ranges_m[i] = 1.0f;
    s.codes[i] = RangeCode::kValid;
    s.intensities[i] = 100.0f;
  }
  s.ranges_m[0] = 1.234f;
  s.ranges_m[1] = 5.432f;
  s.ranges_m[2] = 0.023f;
  s.ranges_m[540] = 1.234f;
  s.intensities[540] = 5432.0f;
  s.ranges_m[600] = std::nanf("");
  s.codes[600] = RangeCode::kNoObject;
}

SimHokuyoParams params_at(std::uint32_t timer_ms) {
  SimHokuyoParams p;
  p.timer_offset_ms = timer_ms;
  return p;
}

std::string send(SimHokuyo& d, const std::string& bytes, double now) {
  d.receive(bytes, now);
  return d.take_output();
}

// A scan's timestamp line: the 24-bit timer in four characters, its checksum and LF.
std::string timestamp_line(std::uint32_t timer_ms) {
  std::string stamp;
  scip::append_encoded(stamp, timer_ms, 4);
  std::string line;
  scip::append_line(line, stamp);
  return line;
}

TEST(ScipEncoder, ChecksumsAndEncodingsOfTheReferencePage) {
  EXPECT_EQ(scip::checksum("00"), 'P');
  EXPECT_EQ(scip::checksum("99"), 'b');
  EXPECT_EQ(scip::checksum("02"), 'R');
  EXPECT_EQ(scip::checksum("0E"), 'e');
  EXPECT_EQ(scip::checksum("Hokuyo"), 'o');
  std::string s;
  scip::append_encoded(s, 1234, 2);
  scip::append_encoded(s, 5432, 3);
  scip::append_encoded(s, 1234, 3);
  scip::append_encoded(s, 23, 3);
  scip::append_encoded(s, 16000000, 4);
  EXPECT_EQ(s, "CB1Dh0CB00Gm2@0");
  std::string p;
  scip::append_parameter(p, "DMIN", "23");
  scip::append_parameter(p, "MODL", "UTM-30LX-EW");
  EXPECT_EQ(p, "DMIN:23;7\nMODL:UTM-30LX-EW;I\n");
  // A full MD scan: 50 lines of 64 characters and one of 43.
  std::string block;
  scip::append_data_block(block, std::string(1081 * 3, '0'));
  EXPECT_EQ(block.size(), 1081u * 3 + 51 * 2);
  EXPECT_EQ(block.find('\n'), 65u);
}

TEST(SimHokuyo, GoldenMdScan) {
  SimHokuyo d(params_at(16000000), golden_source, 0.0);
  EXPECT_EQ(send(d, "MD0000000200001\n", 0.0), "MD0000000200001\n00P\n\n");
  d.step(0.030);
  EXPECT_EQ(d.take_output(), "MD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n");
  d.step(0.2);
  EXPECT_EQ(d.take_output(), "");  // one scan asked, one sent
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  EXPECT_TRUE(d.laser_on());
}

TEST(SimHokuyo, GoldenMeScan) {
  SimHokuyo d(params_at(16000000), golden_source, 0.0);
  EXPECT_EQ(send(d, "ME0540054000001\n", 0.0), "ME0540054000001\n00P\n\n");
  d.step(0.030);
  EXPECT_EQ(d.take_output(), "ME0540054000000\n99b\nm2@0?\n0CB1DhB\n\n");
}

TEST(SimHokuyo, GoldenTm1AndUnknownCommand) {
  SimHokuyo d(params_at(0x123456), golden_source, 0.0);
  EXPECT_EQ(send(d, "TM0\n", 0.0), "TM0\n00P\n\n");
  EXPECT_EQ(send(d, "TM1\n", 0.0), "TM1\n00P\n4SAF>\n\n");
  EXPECT_EQ(send(d, "TM2\n", 0.0), "TM2\n00P\n\n");
  EXPECT_EQ(send(d, "XX\n", 0.0), "XX\n0Ee\n\n");
}

TEST(SimHokuyo, GoldenVvOfTheRealCapture) {
  SimHokuyoParams p;
  p.vendor = "Hokuyo Automatic Co.,Ltd.";
  p.product = "SOKUIKI Sensor URG-04LX-UG01(Simple-URG)";
  p.firmware = "3.4.03(17/Dec./2012)";
  p.protocol = "SCIP 2.0";
  p.serial = "H1510998";
  SimHokuyo d(p, golden_source, 0.0);
  EXPECT_EQ(send(d, "VV\n", 0.0),
            "VV\n00P\nVEND:Hokuyo Automatic Co.,Ltd.;[\nPROD:SOKUIKI Sensor "
            "URG-04LX-UG01(Simple-URG);[\nFIRM:3.4.03(17/Dec./2012);T\nPROT:SCIP 2.0;N\n"
            "SERI:H1510998;V\n\n");
}

TEST(SimHokuyo, PpIsTheUtm30lxParameterSet) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  EXPECT_EQ(send(d, "PP\n", 0.0),
            "PP\n00P\nMODL:UTM-30LX-EW;I\nDMIN:23;7\nDMAX:60000;J\nARES:1440;^\nAMIN:0;?\n"
            "AMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U\n\n");
}

TEST(SimHokuyo, IiReportsStateAndTimer) {
  SimHokuyo d(params_at(0xabcdef), golden_source, 0.0);
  const std::string idle = send(d, "II\n", 0.0);
  EXPECT_NE(idle.find("LASR:OFF;"), std::string::npos);
  EXPECT_NE(idle.find("MESM:000 Idle;"), std::string::npos);
  EXPECT_NE(idle.find("TIME:abcdef;"), std::string::npos);
  (void)send(d, "BM\n", 0.0);
  EXPECT_NE(send(d, "II\n", 0.0).find("LASR:ON;"), std::string::npos);
}

TEST(SimHokuyo, StringCharactersAreEchoedAndCrLfAccepted) {
  SimHokuyo d(params_at(0x123456), golden_source, 0.0);
  EXPECT_EQ(send(d, "BM;ab.1\r\n", 0.0), "BM;ab.1\n00P\n\n");
  EXPECT_EQ(send(d, "QT;x\r", 0.0), "QT;x\n00P\n\n");
  EXPECT_EQ(send(d, "BM;bad!\n", 0.0), "BM;bad!\n0Cc\n\n");
  EXPECT_EQ(send(d, "BM;12345678901234567\n", 0.0), "BM;12345678901234567\n0Cc\n\n");
  // Fragments are assembled into one command.
  d.receive(std::string("T"), 0.0);
  d.receive(std::string("M0;q\n"), 0.0);
  EXPECT_EQ(d.take_output(), "TM0;q\n00P\n\n");
}

TEST(SimHokuyo, StateRules) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  EXPECT_EQ(send(d, "GD0000108001\n", 0.0), "GD0000108001\n10Q\n\n");  // laser off
  EXPECT_EQ(send(d, "TM1\n", 0.0), "TM1\n04T\n\n");                    // not in TM mode
  EXPECT_EQ(send(d, "TM2\n", 0.0), "TM2\n03S\n\n");
  EXPECT_EQ(send(d, "TM3\n", 0.0), "TM3\n01Q\n\n");
  EXPECT_EQ(send(d, "TM\n", 0.0), "TM\n0Cc\n\n");
  EXPECT_EQ(send(d, "BM\n", 0.0), "BM\n00P\n\n");
  EXPECT_EQ(send(d, "BM\n", 0.0), "BM\n02R\n\n");
  EXPECT_EQ(send(d, "BMX\n", 0.0), "BMX\n0Dd\n\n");
  EXPECT_EQ(send(d, "QT\n", 0.0), "QT\n00P\n\n");
  EXPECT_FALSE(d.laser_on());
  EXPECT_EQ(send(d, "TM0\n", 0.0), "TM0\n00P\n\n");
  EXPECT_EQ(d.state(), DeviceState::kTimeAdjust);
  EXPECT_EQ(send(d, "TM0\n", 0.0), "TM0\n02R\n\n");
  EXPECT_EQ(send(d, "MD0000108001000\n", 0.0), "MD0000108001000\n10Q\n\n");
  EXPECT_EQ(send(d, "BM\n", 0.0), "BM\n10Q\n\n");
  EXPECT_EQ(send(d, "QT\n", 0.0), "QT\n00P\n\n");  // QT leaves TM mode on the UTM
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  // Streaming: TM0 is refused.
  EXPECT_EQ(send(d, "MD0000108001000\n", 0.0), "MD0000108001000\n00P\n\n");
  EXPECT_EQ(d.state(), DeviceState::kStreaming);
  EXPECT_EQ(send(d, "TM0\n", 0.001), "TM0\n10Q\n\n");
}

// SCIP 2.0, 8.7: SS is accepted over USB and Ethernet (it would apply on RS-232C); RS restores
// the default bit rate.
TEST(SimHokuyo, SsBitRate) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  EXPECT_EQ(d.bit_rate(), 115200u);
  EXPECT_EQ(send(d, "SS115200\n", 0.0), "SS115200\n03S\n\n");  // already at that rate
  EXPECT_EQ(send(d, "SS500000;a\n", 0.0), "SS500000;a\n00P\n\n");
  EXPECT_EQ(d.bit_rate(), 500000u);
  EXPECT_EQ(send(d, "SS12x456\n", 0.0), "SS12x456\n01Q\n\n");  // not a number
  EXPECT_EQ(send(d, "SS123456\n", 0.0), "SS123456\n02R\n\n");  // not a SCIP bit rate
  EXPECT_EQ(send(d, "SS11520\n", 0.0), "SS11520\n0Cc\n\n");
  EXPECT_EQ(send(d, "SS1152000\n", 0.0), "SS1152000\n0Dd\n\n");
  EXPECT_EQ(d.bit_rate(), 500000u);  // refused requests change nothing
  EXPECT_EQ(send(d, "RS\n", 0.0), "RS\n00P\n\n");
  EXPECT_EQ(d.bit_rate(), 115200u);
  // The link itself is unchanged: the next command is answered as before.
  EXPECT_EQ(send(d, "BM\n", 0.0), "BM\n00P\n\n");
}

// SCIP 2.0, 8.8: "UTM-30LX is not compatible to this command".
TEST(SimHokuyo, CrMotorSpeedIsIncompatibleOnTheUtm) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  EXPECT_EQ(send(d, "CR00\n", 0.0), "CR00\n04T\n\n");
  EXPECT_EQ(send(d, "CR10;q\n", 0.0), "CR10;q\n04T\n\n");
  EXPECT_EQ(send(d, "CR99\n", 0.0), "CR99\n04T\n\n");
  EXPECT_EQ(send(d, "CR1x\n", 0.0), "CR1x\n01Q\n\n");
  EXPECT_EQ(send(d, "CR11\n", 0.0), "CR11\n02R\n\n");
  EXPECT_EQ(send(d, "CR5\n", 0.0), "CR5\n0Cc\n\n");
  EXPECT_EQ(send(d, "CR050\n", 0.0), "CR050\n0Dd\n\n");
  EXPECT_NE(send(d, "PP\n", 0.0).find("\nSCAN:2400;U\n"), std::string::npos);  // speed unchanged
}

TEST(SimHokuyo, MeasurementParameterErrors) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  EXPECT_EQ(send(d, "MD1081108001000\n", 0.0), "MD1081108001000\n01Q\n\n");  // start > AMAX
  EXPECT_EQ(send(d, "MDx000108001000\n", 0.0), "MDx000108001000\n01Q\n\n");
  EXPECT_EQ(send(d, "MD00001x8001000\n", 0.0), "MD00001x8001000\n02R\n\n");
  EXPECT_EQ(send(d, "MD000010800x000\n", 0.0), "MD000010800x000\n03S\n\n");
  EXPECT_EQ(send(d, "MD0000200001000\n", 0.0), "MD0000200001000\n04T\n\n");  // end > AMAX
  EXPECT_EQ(send(d, "MD0500040001000\n", 0.0), "MD0500040001000\n05U\n\n");  // end < start
  EXPECT_EQ(send(d, "MD0000108001x00\n", 0.0), "MD0000108001x00\n06V\n\n");
  EXPECT_EQ(send(d, "MD000010800100x\n", 0.0), "MD000010800100x\n07W\n\n");
  EXPECT_EQ(send(d, "MD00001080010\n", 0.0), "MD00001080010\n0Cc\n\n");
  EXPECT_EQ(send(d, "MD00001080010000\n", 0.0), "MD00001080010000\n0Dd\n\n");
  EXPECT_EQ(d.state(), DeviceState::kIdle);
}

// Splits the device's output into replies (each ends in an empty line).
std::vector<std::string> replies(const std::string& out) {
  std::vector<std::string> r;
  std::size_t from = 0;
  for (std::size_t at = out.find("\n\n"); at != std::string::npos; at = out.find("\n\n", from)) {
    r.push_back(out.substr(from, at + 2 - from));
    from = at + 2;
  }
  return r;
}

std::uint32_t decode4(std::string_view s) {
  std::uint32_t v = 0;
  for (char c : s.substr(0, 4)) v = (v << 6) | static_cast<std::uint32_t>(c - 0x30);
  return v;
}

TEST(SimHokuyo, MdStreamCadenceOnAVirtualClock) {
  SimHokuyo d(params_at(1000), golden_source, 0.0);
  (void)send(d, "MD0000108001000\n", 0.0);
  std::vector<double> arrivals;
  std::vector<std::uint32_t> stamps;
  for (int ms = 1; ms <= 1000; ++ms) {
    d.step(ms * 1e-3);
    const std::string out = d.take_output();
    for (const std::string& frame : replies(out)) {
      ASSERT_EQ(frame.substr(0, 20), "MD0000108001000\n99b\n");
      stamps.push_back(decode4(frame.substr(20, 4)));
      arrivals.push_back(ms * 1e-3);
      // 1081 x 3 characters: 50 lines of 64 and one of 43, each with checksum + LF.
      EXPECT_EQ(frame.size(), 20u + 6 + 1081 * 3 + 51 * 2 + 1);
    }
  }
  ASSERT_EQ(arrivals.size(), 40u);  // 40 Hz
  for (std::size_t i = 1; i < stamps.size(); ++i) {
    EXPECT_EQ(stamps[i] - stamps[i - 1], 25u);
    EXPECT_NEAR(arrivals[i] - arrivals[i - 1], 0.025, 0.0011);
  }
  EXPECT_EQ(stamps[0], 1000u);
  // The data of a revolution is complete 1081 steps after step 0: 18.77 ms.
  EXPECT_NEAR(arrivals[0], 0.019, 0.0011);
}

TEST(SimHokuyo, IntervalAndScanCount) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  (void)send(d, "MS0000108001103\n", 0.0);  // every other revolution, three scans
  d.step(1.0);
  const std::vector<std::string> frames = replies(d.take_output());
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].substr(0, 15), "MS0000108001102");
  EXPECT_EQ(frames[2].substr(0, 15), "MS0000108001100");
  EXPECT_EQ(decode4(frames[1].substr(20)) - decode4(frames[0].substr(20)), 50u);
  // 2-character encoding: 1081 x 2 = 2162 characters.
  EXPECT_EQ(frames[0].size(), 20u + 6 + 2162 + 34 * 2 + 1);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
}

TEST(SimHokuyo, GdReturnsTheNextRevolutionWithErrorCodesAndClusters) {
  SimHokuyo d(params_at(16000000), golden_source, 0.0);
  (void)send(d, "BM\n", 0.0);
  EXPECT_EQ(send(d, "GD0000000201\n", 0.001), "");
  d.step(0.05);
  EXPECT_EQ(
      d.take_output(), "GD0000000201\n00P\n" + [&] {
        std::string stamp;
        scip::append_encoded(stamp, 16000025, 4);
        std::string line;
        scip::append_line(line, stamp);
        return line;
      }() + "0CB1Dh00Gi\n\n");
  // Cluster of 3 steps reports the nearest: 23 mm. Step 600 is "no object" (code 1).
  (void)send(d, "GD0000000203\n", 0.05);
  d.step(0.1);
  EXPECT_NE(d.take_output().find("\n00G"), std::string::npos);
  (void)send(d, "GD0600060001\n", 0.1);
  d.step(0.15);
  EXPECT_NE(d.take_output().find("\n001"), std::string::npos);
}

// GE is GD with intensities (urg_library's single range + intensity scan): the golden ME vector
// of reference/hokuyo-scip.md (step 540: 1234 mm, intensity 5432) as one single scan.
TEST(SimHokuyo, GeReturnsOneScanWithIntensities) {
  SimHokuyo d(params_at(16000000), golden_source, 0.0);
  EXPECT_EQ(send(d, "GE0540054000\n", 0.0), "GE0540054000\n10Q\n\n");  // laser off
  (void)send(d, "BM\n", 0.0);
  EXPECT_EQ(send(d, "GE0540054000\n", 0.001), "");
  d.step(0.05);
  const std::string stamp_line = timestamp_line(16000025);
  EXPECT_EQ(d.take_output(), "GE0540054000\n00P\n" + stamp_line + "0CB1DhB\n\n");
  // The whole scan: 1081 x 6 characters = 101 lines of 64 and one of 22.
  (void)send(d, "GE0000108000\n", 0.05);
  d.step(0.1);
  const std::string out = d.take_output();
  EXPECT_EQ(out.size(), 13u + 4 + 6 + 1081 * 6 + 102 * 2 + 1);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
}

// A wrapped load seen through its film: at step 10 the first echo is the film (0.8 m), then the
// block behind it (1.5 m) and the wall (2.0 m); step 20 has two echoes; every other step one.
void multi_echo_source(double stamp, std::uint64_t index, Scan& s) {
  golden_source(stamp, index, s);
  s.echoes = 3;
  const float none = std::nanf("");
  for (auto& extra : s.extra_echoes_m) extra = {none, none};
  s.ranges_m[10] = 0.8f;
  s.extra_echoes_m[10] = {1.5f, 2.0f};
  s.extra_echoes_m[20] = {3.0f, none};
}

// Every scan in `bytes`, as the driver's decoder reads it.
std::vector<Scan> decoded_scans(const std::string& bytes, hokuyo::scip::DecoderCounters& counters) {
  hokuyo::scip::Decoder decoder;
  decoder.set_range_limits(23, 60000);
  std::vector<Scan> scans;
  auto target = std::make_unique<Scan>();
  decoder.set_scan_target(target.get());
  for (const char c : bytes) {
    if (decoder.feed(static_cast<std::uint8_t>(c)) == hokuyo::scip::Event::kScan)
      scans.push_back(*target);
  }
  counters = decoder.counters();
  return scans;
}

// HD (SCIP 2.0, multi-echo single scan): each later echo of a step follows an '&'.
TEST(SimHokuyo, HdPutsEachLaterEchoAfterAnAmpersand) {
  SimHokuyo d(params_at(16000000), multi_echo_source, 0.0);
  (void)send(d, "BM\n", 0.0);
  EXPECT_EQ(send(d, "HD0010001100\n", 0.001), "");
  d.step(0.05);
  const std::string stamp_line = timestamp_line(16000025);
  std::string data;
  scip::append_encoded(data, 800, 3);
  data.push_back('&');
  scip::append_encoded(data, 1500, 3);
  data.push_back('&');
  scip::append_encoded(data, 2000, 3);
  scip::append_encoded(data, 1000, 3);  // step 11: one echo, no '&'
  std::string data_line;
  scip::append_line(data_line, data);
  EXPECT_EQ(data.size(), 3u + 1 + 3 + 1 + 3 + 3);
  EXPECT_EQ(d.take_output(), "HD0010001100\n00P\n" + stamp_line + data_line + "\n");
}

// ND and NE streams decode in the project's own driver with every echo where it was, and MD of
// the same scene sends the first echo only.
TEST(SimHokuyo, NdAndNeStreamsCarryEveryEchoToTheDriver) {
  for (const std::string cmd : {"ND0000108001001\n", "NE0000108001001\n"}) {
    SCOPED_TRACE(cmd);
    SimHokuyo d(params_at(0), multi_echo_source, 0.0);
    (void)send(d, "BM\n", 0.0);
    (void)send(d, cmd, 0.0);
    d.step(0.05);
    hokuyo::scip::DecoderCounters counters;
    const std::vector<Scan> scans = decoded_scans(d.take_output(), counters);
    ASSERT_EQ(scans.size(), 1u);
    EXPECT_EQ(counters.checksum_errors, 0u);
    EXPECT_EQ(counters.malformed, 0u);
    const Scan& s = scans[0];
    ASSERT_EQ(s.count, 1081);
    EXPECT_NEAR(s.ranges_m[10], 0.8f, 1e-6);
    EXPECT_NEAR(s.extra_echoes_m[10][0], 1.5f, 1e-6);
    EXPECT_NEAR(s.extra_echoes_m[10][1], 2.0f, 1e-6);
    EXPECT_NEAR(s.extra_echoes_m[20][0], 3.0f, 1e-6);
    EXPECT_TRUE(std::isnan(s.extra_echoes_m[20][1]));
    EXPECT_TRUE(std::isnan(s.extra_echoes_m[30][0]));
    EXPECT_NEAR(s.ranges_m[540], 1.234f, 1e-6);
    if (cmd[1] == 'E') {
      EXPECT_TRUE(s.has_intensity);
      EXPECT_EQ(s.intensities[540], 5432.0f);  // the first echo's intensity
      EXPECT_EQ(s.intensities[10], 100.0f);
    }
  }
  SimHokuyo d(params_at(0), multi_echo_source, 0.0);
  (void)send(d, "BM\n", 0.0);
  (void)send(d, "MD0000108001001\n", 0.0);
  d.step(0.05);
  const std::string md = d.take_output();
  EXPECT_EQ(md.find('&'), std::string::npos);
  hokuyo::scip::DecoderCounters counters;
  const std::vector<Scan> scans = decoded_scans(md, counters);
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_NEAR(scans[0].ranges_m[10], 0.8f, 1e-6);
}

TEST(SimHokuyo, TimerDriftAndWrap) {
  SimHokuyoParams p;
  p.drift_ppm = 100.0;
  SimHokuyo d(p, golden_source, 0.0);
  EXPECT_EQ(d.timer_ms(10.5), 10501u);
  EXPECT_EQ(d.timer_ms(600.5), 600560u);
  // The revolutions follow the device clock: 25 ms of its time is 25 ms / (1 + 1e-4) of ours.
  EXPECT_NEAR(d.revolution_start_s(40000), 1000.0 / 1.0001, 1e-9);
  d.set_timer_near_wrap(1.0, 10);
  EXPECT_EQ(d.timer_ms(1.0), (1u << 24) - 10u);
  EXPECT_EQ(d.timer_ms(1.0 + 0.0200), 10u);  // 20 ms later (plus 100 ppm), wrapped
  // RS restarts the timer at 0.
  (void)send(d, "RS\n", 2.0);
  EXPECT_EQ(d.timer_ms(2.5), 500u);
}

TEST(SimHokuyo, ScanObserverGetsTheTruth) {
  SimHokuyoParams p;
  p.drift_ppm = -50.0;
  p.timer_offset_ms = 777;
  SimHokuyo d(p, golden_source, 0.0);
  std::vector<Scan> seen;
  d.set_scan_observer([&](const Scan& s) { seen.push_back(s); });
  (void)send(d, "MD0000108001000\n", 0.0);
  d.step(0.2);
  ASSERT_GE(seen.size(), 7u);
  for (std::size_t k = 0; k < seen.size(); ++k) {
    EXPECT_DOUBLE_EQ(seen[k].stamp_s, d.revolution_start_s(k));
    EXPECT_EQ(seen[k].sensor_timestamp_ms, d.timer_ms(seen[k].stamp_s));
    EXPECT_EQ(seen[k].scan_counter, k);
  }
}

TEST(SimHokuyo, FaultCorruptChecksum) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  (void)send(d, "MD0000108001000\n", 0.0);
  d.corrupt_checksums(1);
  d.step(0.05);
  const std::vector<std::string> frames = replies(d.take_output());
  ASSERT_EQ(frames.size(), 2u);
  const auto line_ok = [](const std::string& frame, int n) {
    std::size_t from = 0;
    for (int i = 0; i < n; ++i) from = frame.find('\n', from) + 1;
    const std::size_t end = frame.find('\n', from);
    const std::string line = frame.substr(from, end - from);
    return scip::checksum(std::string_view(line).substr(0, line.size() - 1)) == line.back();
  };
  EXPECT_FALSE(line_ok(frames[0], 3));  // the first data line
  EXPECT_TRUE(line_ok(frames[0], 4));
  EXPECT_TRUE(line_ok(frames[1], 3));
  EXPECT_EQ(frames[0].size(), frames[1].size());
}

TEST(SimHokuyo, FaultDropBytes) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  (void)send(d, "MD0000108001000\n", 0.0);
  d.drop_bytes(100);
  d.step(0.02);
  const std::string first = d.take_output();
  d.step(0.045);
  const std::string second = d.take_output();
  EXPECT_EQ(first.size() + 100, second.size());
}

TEST(SimHokuyo, FaultStall) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  (void)send(d, "MD0000108001000\n", 0.0);
  d.step(0.1);
  EXPECT_EQ(replies(d.take_output()).size(), 4u);
  d.stall(0.1, 0.5);
  EXPECT_EQ(send(d, "VV\n", 0.2), "");  // a hung unit answers nothing
  d.step(0.6);
  EXPECT_EQ(d.take_output(), "");
  d.step(0.7);
  EXPECT_EQ(replies(d.take_output()).size(), 4u);  // back, still streaming
}

TEST(SimHokuyo, FaultDisconnectAndConnectionClosed) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  (void)send(d, "MD0000108001000\n", 0.0);
  EXPECT_FALSE(d.take_disconnect_request());
  d.disconnect();
  EXPECT_TRUE(d.take_disconnect_request());
  EXPECT_FALSE(d.take_disconnect_request());
  d.connection_closed(0.01);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  EXPECT_FALSE(d.laser_on());
  d.step(0.2);
  EXPECT_EQ(d.take_output(), "");
}

TEST(SimHokuyo, FaultAbnormalStateRecoversOnlyWithRb) {
  SimHokuyoParams p;
  p.boot_time_s = 2.0;
  SimHokuyo d(p, golden_source, 0.0);
  EXPECT_EQ(d.state(), DeviceState::kBooting);
  EXPECT_EQ(send(d, "BM\n", 0.5), "BM\n10Q\n\n");  // booting
  EXPECT_EQ(send(d, "TM0\n", 0.5), "TM0\n10Q\n\n");
  EXPECT_NE(send(d, "II\n", 0.5).find("MESM:001 Booting;"), std::string::npos);
  d.step(2.0);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  (void)send(d, "MD0000108001000\n", 2.0);
  d.enter_abnormal();
  EXPECT_EQ(send(d, "VV\n", 2.1), "VV\n0Ll\n\n");
  EXPECT_EQ(send(d, "QT\n", 2.1), "QT\n0Ll\n\n");
  EXPECT_EQ(send(d, "RB\n", 2.2), "RB\n01Q\n\n");
  EXPECT_EQ(send(d, "RB\n", 3.5), "RB\n01Q\n\n");  // too late: counts as a first RB again
  EXPECT_EQ(send(d, "RB\n", 4.0), "RB\n00P\n\n");
  EXPECT_EQ(d.state(), DeviceState::kBooting);
  EXPECT_TRUE(d.take_disconnect_request());
  EXPECT_EQ(d.reboots(), 1u);
  d.step(5.99);
  EXPECT_EQ(d.state(), DeviceState::kBooting);
  d.step(6.0);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  EXPECT_EQ(send(d, "BM\n", 6.0), "BM\n00P\n\n");
}

TEST(SimHokuyo, FaultSlowBoot) {
  SimHokuyo d(SimHokuyoParams{}, golden_source, 0.0);
  d.set_boot_time(8.0);
  d.reboot(1.0);
  d.step(8.9);
  EXPECT_EQ(d.state(), DeviceState::kBooting);
  EXPECT_EQ(send(d, "MD0000108001000\n", 8.9), "MD0000108001000\n10Q\n\n");
  d.step(9.0);
  EXPECT_EQ(d.state(), DeviceState::kIdle);
  EXPECT_EQ(d.timer_ms(9.0), 8000u);  // the timer restarted at the reboot
}

}  // namespace
}  // namespace forklift::sim
