#include "hal/linux/tcp_stream.hpp"

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <string>
#include <thread>
#include <vector>

#include "bytes_of.hpp"

namespace forklift::hal {
namespace {

using testing::bytes_of;

// Reads until `want` bytes came or the stream failed; waits in between.
std::string read_exactly(ByteStream& s, std::size_t want, double timeout_s = 2.0) {
  std::string out;
  std::array<std::uint8_t, 256> buf{};
  while (out.size() < want) {
    auto ready = s.wait_readable(timeout_s);
    if (!ready || !*ready) break;
    auto n = s.read(buf);
    if (!n) break;
    out.append(reinterpret_cast<const char*>(buf.data()), *n);
  }
  return out;
}

struct Connected {
  TcpListener listener;
  std::unique_ptr<TcpStream> client;
  std::unique_ptr<TcpStream> server;
};

Connected connect_pair() {
  auto listener = TcpListener::listen("127.0.0.1", 0);
  EXPECT_TRUE(listener.ok());
  EXPECT_NE(listener->port(), 0);
  auto client = TcpStream::connect("127.0.0.1", listener->port(), 1.0);
  EXPECT_TRUE(client.ok());
  auto server = listener->accept(1.0);
  EXPECT_TRUE(server.ok());
  return {std::move(*listener), std::move(*client), std::move(*server)};
}

TEST(TcpStream, EchoesInBothDirections) {
  auto c = connect_pair();
  ASSERT_TRUE(c.client && c.server);
  EXPECT_TRUE(c.client->is_open());

  ASSERT_EQ(c.client->write(bytes_of("VV\n")).value(), 3U);
  EXPECT_EQ(read_exactly(*c.server, 3), "VV\n");
  ASSERT_EQ(c.server->write(bytes_of("VV\n00P\n")).value(), 7U);
  EXPECT_EQ(read_exactly(*c.client, 7), "VV\n00P\n");
}

TEST(TcpStream, ReadWithNothingAvailableReturnsZeroWithoutBlocking) {
  auto c = connect_pair();
  std::array<std::uint8_t, 16> buf{};
  auto n = c.client->read(buf);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 0U);
  auto ready = c.client->wait_readable(0.01);
  ASSERT_TRUE(ready.ok());
  EXPECT_FALSE(*ready);
}

TEST(TcpStream, PeerCloseIsDisconnectedAfterDraining) {
  auto c = connect_pair();
  ASSERT_EQ(c.server->write(bytes_of("last")).value(), 4U);
  c.server->close();
  EXPECT_FALSE(c.server->is_open());
  EXPECT_EQ(read_exactly(*c.client, 4), "last");
  ASSERT_TRUE(c.client->wait_readable(1.0).value());
  std::array<std::uint8_t, 16> buf{};
  auto n = c.client->read(buf);
  ASSERT_FALSE(n.ok());
  EXPECT_EQ(n.error().code, ErrorCode::kDisconnected);
}

TEST(TcpStream, WriteToClosedPeerIsDisconnectedNotSigpipe) {
  auto c = connect_pair();
  c.server.reset();
  // The first write may still be accepted by the kernel; the RST then fails a later one with EPIPE.
  Result<std::size_t> r = std::size_t{0};
  for (int i = 0; i < 100 && r.ok(); ++i) {
    r = c.client->write(bytes_of("ping"));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDisconnected);
}

TEST(TcpStream, OperationsOnClosedStreamFail) {
  auto c = connect_pair();
  c.client->close();
  std::array<std::uint8_t, 4> buf{};
  EXPECT_EQ(c.client->read(buf).error().code, ErrorCode::kDisconnected);
  EXPECT_EQ(c.client->write(bytes_of("x")).error().code, ErrorCode::kDisconnected);
}

TEST(TcpStream, ConnectToClosedPortIsRefused) {
  std::uint16_t port = 0;
  {
    auto listener = TcpListener::listen("127.0.0.1", 0);
    ASSERT_TRUE(listener.ok());
    port = listener->port();
  }  // closed again: nobody listens there now
  auto r = TcpStream::connect("127.0.0.1", port, 1.0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
  EXPECT_EQ(r.error().sys_errno, ECONNREFUSED);
  EXPECT_STREQ(r.error().what, "tcp connect failed");
}

TEST(TcpStream, ConnectTimesOutWhenTheListenQueueIsFull) {
  // A listener that never accepts with backlog 0: once its queue is full the kernel drops further
  // SYNs, so the next connect hangs until our timeout.
  auto listener = TcpListener::listen("127.0.0.1", 0, 0);
  ASSERT_TRUE(listener.ok());
  std::vector<std::unique_ptr<TcpStream>> fillers;
  Result<std::unique_ptr<TcpStream>> r = Error{ErrorCode::kIo};
  for (int i = 0; i < 8; ++i) {
    r = TcpStream::connect("127.0.0.1", listener->port(), 0.2);
    if (!r.ok()) break;
    fillers.push_back(std::move(*r));
  }
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_STREQ(r.error().what, "tcp connect timed out");
}

TEST(TcpStream, UnresolvableHostIsNotFound) {
  auto r = TcpStream::connect("no such host.invalid", 80, 0.5);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

TEST(TcpListener, AcceptTimesOutWithoutClient) {
  auto listener = TcpListener::listen("127.0.0.1", 0);
  ASSERT_TRUE(listener.ok());
  auto r = listener->accept(0.05);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
}

TEST(TcpListener, ListenOnAPortInUseFails) {
  auto first = TcpListener::listen("127.0.0.1", 0);
  ASSERT_TRUE(first.ok());
  auto second = TcpListener::listen("127.0.0.1", first->port());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.error().sys_errno, EADDRINUSE);
}

}  // namespace
}  // namespace forklift::hal
