#include "tlsbim/simulators/tls/tls_unit_simulator.hpp"

#include <modbus/modbus.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <set>
#include <span>
#include <thread>
#include <vector>

#include "tlsbim/devices/device_error.hpp"
#include "tlsbim/devices/tls/modbus_request.hpp"
#include "tlsbim/devices/tls/register_map.hpp"
#include "tlsbim/devices/tls/stream_codec.hpp"
#include "tlsbim/devices/tls/tcp_socket.hpp"
#include "tlsbim/common/random.hpp"
#include "tlsbim/scene/odometry.hpp"
#include "tlsbim/simulators/simulated_session.hpp"
#include "tlsbim/simulators/tls_simulator.hpp"

namespace tlsbim::sim {
namespace {

namespace reg = dev::tls::reg;
namespace modbus = dev::tls::modbus;
using dev::tls::TcpSocket;
using dev::tls::TlsErrorCode;
using dev::tls::TlsState;
using std::chrono::milliseconds;

constexpr milliseconds kAcceptPoll{50};
constexpr milliseconds kRequestTimeout{2000};
constexpr milliseconds kSendTimeout{5000};
constexpr int kPollMs = 50;

// True once the client has closed or reset its end: a data thread waiting for the scan's
// next block stops instead of lingering until the block exists.
bool peer_gone(const TcpSocket& socket) {
  pollfd p{socket.fd(), POLLRDHUP, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR | POLLNVAL)) != 0;
}

struct Worker {
  std::thread thread;
  std::shared_ptr<std::atomic<bool>> done;
};

class TlsUnitSimulatorImpl final : public TlsUnitSimulator {
 public:
  TlsUnitSimulatorImpl(const TriangleMesh& mesh, const WorldState& world, const TlsUnitSimulatorConfig& config)
      : mesh_(mesh), world_(world), config_(config), faults_(config.faults) {
    reset_fault_counters();
  }
  ~TlsUnitSimulatorImpl() override {
    stop();
    if (mapping_ != nullptr) modbus_mapping_free(mapping_);
  }

  Status init();
  std::uint16_t modbus_port() const override { return modbus_port_; }
  std::uint16_t data_port() const override { return data_port_; }
  void set_faults(const TlsFaults& faults) override {
    std::lock_guard lock(mutex_);
    faults_ = faults;
    reset_fault_counters();
    changed_.notify_all();  // a held scan may go on
  }
  std::uint64_t blocks_sent() const override { return blocks_sent_.load(); }
  void stop() override;

 private:
  template <class F>
  void spawn(F&& body);
  void accept_loop(const TcpSocket& listener, bool modbus);
  void serve_modbus(TcpSocket socket);
  bool handle_modbus(modbus_t* ctx, const TcpSocket& socket, const dev::tls::modbus::Mbap& header, std::span<const std::uint8_t> adu);
  bool reply_exception(const TcpSocket& socket, const dev::tls::modbus::Mbap& request, std::uint8_t function, std::uint8_t code);
  std::uint8_t start_scan_locked();
  void abort_locked();
  void run_scan(std::uint32_t generation, ScannerModel model, Eigen::Isometry3d T_world_scanner, std::uint64_t seed);
  void serve_data(TcpSocket socket);
  void stream_blocks(const TcpSocket& socket, std::uint32_t first_block, std::uint32_t generation, int cut_after,
                     int garbage_after);
  void send_empty(const TcpSocket& socket, std::uint32_t block, std::uint32_t flags);
  void publish_locked();
  void reset_fault_counters() {
    requests_seen_ = 0;
    dropped_ = false;
    cuts_left_ = faults_.cut_stream_times;
    garbage_left_ = faults_.garbage_times;
  }
  void track(int fd, bool open) {
    std::lock_guard lock(threads_mutex_);
    if (open) open_fds_.insert(fd);
    else open_fds_.erase(fd);
  }

  TriangleMesh mesh_;
  const WorldState& world_;
  TlsUnitSimulatorConfig config_;
  std::uint16_t modbus_port_ = 0, data_port_ = 0;

  std::mutex mutex_;  // guards everything below up to the sockets
  std::condition_variable changed_;
  modbus_mapping_t* mapping_ = nullptr;
  dev::tls::TlsStatus status_;
  TlsFaults faults_;
  int requests_seen_ = 0, cuts_left_ = 0, garbage_left_ = 0;
  bool dropped_ = false;
  std::atomic<std::uint32_t> generation_{0};
  // The current scan's points: while it is cast, a buffer with room for every ray of which
  // the first points_ready_ are final (rows finished in order); once complete, the scan.
  std::shared_ptr<const PointCloud> cloud_;
  std::size_t points_ready_ = 0;
  bool ready_ = false, aborted_ = false;  // ready_: every row cast, block_count final
  std::unique_ptr<ClockScope> scan_hold_;  // while the current scan is cast
  void hold_time_locked() {
    if (config_.clock && !scan_hold_) scan_hold_ = config_.clock->hold();
  }
  // A stalled head (TlsFaults::hold_scan_after_rows): a data client that waits for its next
  // block meanwhile lets time pass (Clock::pass_time), so that the session's scan timeout runs
  // out in simulated time; the abort it sends ends the hang before it is answered.
  bool head_hung_ = false, hang_passes_time_ = false;
  std::unique_ptr<ClockScope> hang_pass_;
  void end_hang_locked() {
    head_hung_ = hang_passes_time_ = false;
    hang_pass_.reset();
  }
  std::atomic<std::uint64_t> blocks_sent_{0};

  TcpSocket modbus_listener_, data_listener_;
  std::atomic<bool> stopping_{false};
  std::thread modbus_accept_, data_accept_;
  std::mutex threads_mutex_;
  std::vector<Worker> workers_;
  std::set<int> open_fds_;
};

Status TlsUnitSimulatorImpl::init() {
  auto m = TcpSocket::listen(config_.host, config_.modbus_port);
  if (!m) return m.error();
  auto d = TcpSocket::listen(config_.host, config_.data_port);
  if (!d) return d.error();
  modbus_listener_ = std::move(m).value();
  data_listener_ = std::move(d).value();
  auto mp = modbus_listener_.local_port();
  auto dp = data_listener_.local_port();
  if (!mp) return mp.error();
  if (!dp) return dp.error();
  modbus_port_ = *mp;
  data_port_ = *dp;
  mapping_ = modbus_mapping_new(reg::kCoilCount, 0, reg::kProgramCount, reg::kInputRegisterCount);
  if (mapping_ == nullptr) return dev::device_error(dev::DeviceErrc::io, "TLS simulator: cannot allocate the Modbus map");
  const auto identity = reg::encode_identity(config_.identity);
  std::copy(identity.begin(), identity.end(), mapping_->tab_input_registers + reg::kVendor);
  dev::tls::TlsProgram program;
  program.horizontal_step_deg = config_.scanner.horizontal_step_deg;
  program.vertical_step_deg = config_.scanner.vertical_step_deg;
  program.vertical_fov_min_deg = config_.scanner.vertical_fov_min_deg;
  program.vertical_fov_max_deg = config_.scanner.vertical_fov_max_deg;
  program.max_range_m = std::min(config_.scanner.max_range, 655.35);
  const auto registers = reg::encode_program(program);
  std::copy(registers.begin(), registers.end(), mapping_->tab_registers);
  status_.data_port = data_port_;
  status_.points_per_block = std::max<std::uint16_t>(config_.points_per_block, 1);
  publish_locked();
  modbus_accept_ = std::thread([this] { accept_loop(modbus_listener_, true); });
  data_accept_ = std::thread([this] { accept_loop(data_listener_, false); });
  return {};
}

void TlsUnitSimulatorImpl::stop() {
  if (stopping_.exchange(true)) return;
  {
    std::lock_guard lock(mutex_);
    scan_hold_.reset();
    end_hang_locked();
    changed_.notify_all();
  }
  {
    std::lock_guard lock(threads_mutex_);
    for (const int fd : open_fds_) ::shutdown(fd, SHUT_RDWR);
  }
  if (modbus_accept_.joinable()) modbus_accept_.join();
  if (data_accept_.joinable()) data_accept_.join();
  for (;;) {
    std::vector<Worker> batch;
    {
      std::lock_guard lock(threads_mutex_);
      batch.swap(workers_);
      for (const int fd : open_fds_) ::shutdown(fd, SHUT_RDWR);
    }
    if (batch.empty()) break;
    for (auto& w : batch) w.thread.join();
  }
  modbus_listener_.close();
  data_listener_.close();
}

template <class F>
void TlsUnitSimulatorImpl::spawn(F&& body) {
  auto done = std::make_shared<std::atomic<bool>>(false);
  std::lock_guard lock(threads_mutex_);
  for (auto it = workers_.begin(); it != workers_.end();) {
    if (it->done->load()) {
      it->thread.join();
      it = workers_.erase(it);
    } else {
      ++it;
    }
  }
  workers_.push_back({std::thread([done, f = std::forward<F>(body)]() mutable {
                        f();
                        done->store(true);
                      }),
                      done});
}

void TlsUnitSimulatorImpl::accept_loop(const TcpSocket& listener, bool modbus) {
  while (!stopping_) {
    auto s = listener.accept(kAcceptPoll);
    if (!s || stopping_) continue;
    track(s->fd(), true);
    if (modbus) spawn([this, sock = std::move(s).value()]() mutable { serve_modbus(std::move(sock)); });
    else spawn([this, sock = std::move(s).value()]() mutable { serve_data(std::move(sock)); });
  }
}

void TlsUnitSimulatorImpl::publish_locked() {
  const auto r = reg::encode_status(status_);
  std::copy(r.begin(), r.end(), mapping_->tab_input_registers + reg::kState);
}

// ---------------------------------------------------------------------------- Modbus

// Frames each request by its MBAP length (libmodbus's modbus_receive frames by the function
// code and ignores the length, so one request of an unknown function desynchronised the stream),
// answers what the register map does not serve with its exception (modbus_request.hpp), and
// hands the rest to libmodbus's modbus_reply over the mapping.
void TlsUnitSimulatorImpl::serve_modbus(TcpSocket socket) {
  modbus_t* ctx = modbus_new_tcp(config_.host.c_str(), modbus_port_);
  if (ctx != nullptr && modbus_set_socket(ctx, socket.fd()) == 0) {
    std::array<std::uint8_t, modbus::kMbapSize + modbus::kMaxPduSize> query{};
    while (!stopping_) {
      pollfd p{socket.fd(), POLLIN, 0};
      const int ready = ::poll(&p, 1, kPollMs);
      if (ready < 0 && errno == EINTR) continue;
      if (ready < 0) break;
      if (ready == 0) continue;
      if (!socket.read_exact(std::span(query.data(), modbus::kMbapSize), kRequestTimeout)) break;
      const modbus::Mbap header = modbus::decode_mbap(std::span<const std::uint8_t, modbus::kMbapSize>(query.data(), modbus::kMbapSize));
      const modbus::MbapVerdict verdict = modbus::check_mbap(header);
      if (verdict == modbus::MbapVerdict::bad_length) break;
      if (!socket.read_exact(std::span(query.data() + modbus::kMbapSize, header.pdu_size()), kRequestTimeout)) break;
      if (verdict == modbus::MbapVerdict::not_modbus) continue;
      if (!handle_modbus(ctx, socket, header, std::span<const std::uint8_t>(query.data(), modbus::kMbapSize + header.pdu_size()))) break;
    }
  }
  if (ctx != nullptr) modbus_free(ctx);  // the socket is ours: modbus_free does not close it
  track(socket.fd(), false);
}

bool TlsUnitSimulatorImpl::reply_exception(const TcpSocket& socket, const modbus::Mbap& request, std::uint8_t function, std::uint8_t code) {
  const auto pdu = modbus::exception_pdu(function, code);
  const std::array<std::uint8_t, modbus::kMbapSize + 2> adu{static_cast<std::uint8_t>(request.transaction >> 8),
                                                            static_cast<std::uint8_t>(request.transaction & 0xFF), 0, 0, 0, 3, request.unit,
                                                            pdu[0], pdu[1]};
  return socket.write_all(adu, kSendTimeout).ok();
}

bool TlsUnitSimulatorImpl::handle_modbus(modbus_t* ctx, const TcpSocket& socket, const modbus::Mbap& header, std::span<const std::uint8_t> adu) {
  const std::span<const std::uint8_t> pdu = adu.subspan(modbus::kMbapSize);
  const int fc = pdu[0];
  std::lock_guard lock(mutex_);
  if (faults_.drop_modbus_at_request > 0 && !dropped_ && ++requests_seen_ >= faults_.drop_modbus_at_request) {
    dropped_ = true;
    return false;
  }
  if (const auto code = modbus::request_exception(pdu)) return reply_exception(socket, header, pdu[0], *code);
  const auto be16 = [&](std::size_t at) { return static_cast<int>((pdu[at] << 8) | pdu[at + 1]); };
  const int address = be16(1);
  const bool ranged = fc == MODBUS_FC_READ_COILS || fc == MODBUS_FC_READ_HOLDING_REGISTERS ||
                      fc == MODBUS_FC_READ_INPUT_REGISTERS || fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS;
  const int count = ranged ? be16(3) : 1;
  const auto covers = [&](int r) { return r >= address && r < address + count; };
  const bool holding = fc == MODBUS_FC_READ_HOLDING_REGISTERS || fc == MODBUS_FC_WRITE_SINGLE_REGISTER ||
                       fc == MODBUS_FC_WRITE_MULTIPLE_REGISTERS;
  if ((fc == MODBUS_FC_READ_INPUT_REGISTERS && covers(faults_.exception_input_register)) ||
      (holding && covers(faults_.exception_holding_register))) {
    return reply_exception(socket, header, pdu[0], faults_.exception_code);
  }
  if (fc == MODBUS_FC_WRITE_SINGLE_COIL && be16(3) == 0xFF00) {
    if (address == reg::kStartCoil) {
      if (const std::uint8_t code = start_scan_locked(); code != 0) return reply_exception(socket, header, pdu[0], code);
    } else if (address == reg::kAbortCoil) {
      abort_locked();
    }
  }
  const bool sent = modbus_reply(ctx, adu.data(), static_cast<int>(adu.size()), mapping_) >= 0;
  std::fill(mapping_->tab_bits, mapping_->tab_bits + reg::kCoilCount, 0);  // coils are triggers
  return sent;
}

std::uint8_t TlsUnitSimulatorImpl::start_scan_locked() {
  if (stopping_) return MODBUS_EXCEPTION_SLAVE_OR_SERVER_FAILURE;
  if (status_.state == TlsState::scanning) return MODBUS_EXCEPTION_SLAVE_OR_SERVER_BUSY;
  reg::ProgramRegisters registers{};
  std::copy(mapping_->tab_registers, mapping_->tab_registers + reg::kProgramCount, registers.begin());
  const auto program = reg::decode_program(registers);
  if (!reg::validate_program(program)) {
    status_.error_code = TlsErrorCode::invalid_program;
    publish_locked();
    return MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
  }
  ScannerModel model = config_.scanner;
  model.horizontal_step_deg = program.horizontal_step_deg;
  model.vertical_step_deg = program.vertical_step_deg;
  model.vertical_fov_min_deg = program.vertical_fov_min_deg;
  model.vertical_fov_max_deg = program.vertical_fov_max_deg;
  model.max_range = program.max_range_m;
  const Eigen::Isometry3d T_world_scanner = world_.T_world_base() * T_base_scanner_true(model);
  const std::uint32_t generation = ++generation_;
  status_.scan_id = static_cast<std::uint16_t>(status_.scan_id == 0xFFFF ? 1 : status_.scan_id + 1);
  // The compensator reads the head's tilt as the scan starts and holds it for the scan.
  dev::tls::TlsCompensator compensator;
  if (const auto reading = compensator_reading(model, T_world_scanner.linear(), derive_seed(config_.seed, 0xC0A1, status_.scan_id))) {
    compensator = {dev::tls::CompensatorState::valid, reading->x_rad, reading->y_rad};
  } else {
    compensator.state = dev::tls::CompensatorState::out_of_range;
  }
  const auto reading_registers = reg::encode_compensator(compensator);
  std::copy(reading_registers.begin(), reading_registers.end(), mapping_->tab_input_registers + reg::kCompensator);
  status_.state = TlsState::scanning;
  status_.progress_pct = 0.0;
  status_.error_code = TlsErrorCode::none;
  status_.point_count = 0;
  status_.block_count = 0;
  cloud_.reset();
  points_ready_ = 0;
  ready_ = false;
  aborted_ = false;
  hold_time_locked();
  publish_locked();
  changed_.notify_all();
  const std::uint64_t seed = unit_scan_seed(config_.seed, status_.scan_id);
  spawn([this, generation, model, T_world_scanner, seed] { run_scan(generation, model, T_world_scanner, seed); });
  return 0;
}

// Abort stops a scan or transfer and discards a finished scan still on the data stream: from
// any state the unit is idle with error code 2 and zero point and block counts (docs).
void TlsUnitSimulatorImpl::abort_locked() {
  ++generation_;
  cloud_.reset();
  points_ready_ = 0;
  ready_ = false;
  aborted_ = status_.scan_id != 0;
  status_.state = TlsState::idle;
  status_.error_code = status_.scan_id != 0 ? TlsErrorCode::aborted : TlsErrorCode::none;
  status_.progress_pct = 0.0;
  status_.point_count = 0;
  status_.block_count = 0;
  scan_hold_.reset();
  end_hang_locked();
  publish_locked();
  changed_.notify_all();
}

// ---------------------------------------------------------------------------- scanning

void TlsUnitSimulatorImpl::run_scan(std::uint32_t generation, ScannerModel model, Eigen::Isometry3d T_world_scanner,
                                    std::uint64_t seed) {
  auto created = TlsSimulator::create(mesh_, model);
  if (!created) {
    std::lock_guard lock(mutex_);
    if (generation != generation_) return;
    status_.state = TlsState::error;
    status_.error_code = TlsErrorCode::simulation_failed;
    publish_locked();
    scan_hold_.reset();
    changed_.notify_all();
    return;
  }
  const TlsSimulator& simulator = *created.value();
  const std::size_t rays = simulator.pattern().rays();
  const double total = static_cast<double>(std::max<std::size_t>(rays, 1));
  // Finished rows are copied here for the data stream; sized for every ray up front so that
  // it never moves while data threads read its finished prefix (this thread only writes past it).
  auto buffer = std::make_shared<PointCloud>();
  buffer->points.resize(rays);
  buffer->intensity.resize(rays);
  {
    std::lock_guard lock(mutex_);
    if (generation != generation_) return;
    cloud_ = buffer;
  }
  std::atomic<std::size_t> done{0};
  ScanOptions options;
  options.seed = seed;
  options.threads = config_.threads;
  options.on_rays_done = [&](std::size_t n) {
    const std::size_t so_far = done += n;
    std::lock_guard lock(mutex_);
    if (generation != generation_ || status_.state != TlsState::scanning) return;
    status_.progress_pct = std::min(99.99, 100.0 * static_cast<double>(so_far) / total);  // 100 % once complete
    publish_locked();
  };
  options.on_rows_done = [&](const FinishedRows& rows) {
    const auto at = static_cast<std::ptrdiff_t>(rows.first_point);
    std::copy(rows.points.begin(), rows.points.end(), buffer->points.begin() + at);
    std::copy(rows.intensity.begin(), rows.intensity.end(), buffer->intensity.begin() + at);
    const std::size_t rows_done = rows.first_row + rows.row_count;
    std::unique_lock lock(mutex_);
    if (generation != generation_) return;
    points_ready_ = rows.first_point + rows.points.size();
    status_.point_count = static_cast<std::uint32_t>(points_ready_);  // so far; final once complete
    status_.block_count = static_cast<std::uint32_t>(points_ready_ / status_.points_per_block);  // whole blocks so far
    publish_locked();
    changed_.notify_all();
    // A stalled head: holding this call holds back every later row (the simulator hands rows
    // out one call at a time), so the scan stays incomplete until the fault is lifted.
    const auto head_moves = [&] {
      const int hold = faults_.hold_scan_after_rows;
      return stopping_ || generation != generation_ || hold < 0 || rows_done < static_cast<std::size_t>(hold);
    };
    if (!head_moves()) {
      scan_hold_.reset();  // a hung head takes time: the client's timeout must run out
      head_hung_ = true;
      changed_.notify_all();
      changed_.wait(lock, head_moves);
      if (!stopping_ && generation == generation_) {  // the fault was lifted: the head moves on
        end_hang_locked();
        hold_time_locked();
      }
    }
  };
  PointCloud cloud = simulator.scan(T_world_scanner, options);
  std::lock_guard lock(mutex_);
  if (generation != generation_) return;
  const std::size_t per_block = status_.points_per_block;
  // The same points as the buffer's prefix (FinishedRows tile the scan), without the spare room.
  points_ready_ = cloud.size();
  cloud_ = std::make_shared<const PointCloud>(std::move(cloud));
  ready_ = true;
  status_.state = TlsState::transferring;
  status_.progress_pct = 100.0;
  status_.point_count = static_cast<std::uint32_t>(points_ready_);
  status_.block_count = static_cast<std::uint32_t>((points_ready_ + per_block - 1) / per_block);
  publish_locked();
  scan_hold_.reset();  // the scan is done at this simulated moment
  changed_.notify_all();
}

// ---------------------------------------------------------------------------- data stream

void TlsUnitSimulatorImpl::send_empty(const TcpSocket& socket, std::uint32_t block, std::uint32_t flags) {
  std::vector<std::uint8_t> frame;
  dev::tls::encode_empty_frame(block, flags, frame);
  (void)socket.write_all(frame, kSendTimeout);
}

void TlsUnitSimulatorImpl::serve_data(TcpSocket socket) {
  using dev::tls::StreamRefusal;
  std::uint8_t raw[dev::tls::kRequestSize];
  auto request = socket.read_exact(raw, kRequestTimeout) ? dev::tls::decode_request(raw)
                                                         : Result<dev::tls::StreamRequest>(dev::device_error(
                                                               dev::DeviceErrc::timeout, "no request"));
  std::uint32_t generation = 0;
  int cut_after = -1, garbage_after = -1;
  std::optional<StreamRefusal> refusal;
  if (!request) {
    refusal = StreamRefusal::bad_request;
  } else {
    std::lock_guard lock(mutex_);
    if (request->scan_id != status_.scan_id || status_.scan_id == 0) refusal = StreamRefusal::unknown_scan;
    else if (aborted_) refusal = StreamRefusal::aborted;
    else if (status_.state == TlsState::error) refusal = StreamRefusal::unknown_scan;  // no points will come
    else if (ready_ && request->first_block > status_.block_count) refusal = StreamRefusal::past_end;
    generation = generation_;
    if (!refusal && faults_.cut_stream_after_blocks >= 0 && cuts_left_ > 0) {
      --cuts_left_;
      cut_after = faults_.cut_stream_after_blocks;
    } else if (!refusal && faults_.garbage_after_blocks >= 0 && garbage_left_ > 0) {
      --garbage_left_;
      garbage_after = faults_.garbage_after_blocks;
    }
  }
  if (stopping_) {
  } else if (refusal) {
    send_empty(socket, static_cast<std::uint32_t>(*refusal), dev::tls::kFlagError);
  } else {
    stream_blocks(socket, request->first_block, generation, cut_after, garbage_after);
  }
  track(socket.fd(), false);
}

// Sends blocks first_block, first_block + 1, ... each as soon as it exists, then the end frame
// once the scan is complete. A scan that is aborted or replaced meanwhile ends the stream
// with a refusal; a scan that is ahead of the client is served without waiting.
void TlsUnitSimulatorImpl::stream_blocks(const TcpSocket& socket, std::uint32_t first_block, std::uint32_t generation,
                                         int cut_after, int garbage_after) {
  using dev::tls::StreamRefusal;
  std::vector<std::uint8_t> frame;
  for (std::uint32_t b = first_block;; ++b) {
    const auto sent = static_cast<int>(b - first_block);
    std::shared_ptr<const PointCloud> cloud;
    std::size_t available = 0, per_block = 1;
    bool end = false;
    {
      std::unique_lock lock(mutex_);
      per_block = status_.points_per_block;
      const auto block_exists = [&] {
        return stopping_ || generation != generation_ || status_.state == TlsState::error || ready_ ||
               points_ready_ >= (static_cast<std::size_t>(b) + 1) * per_block;
      };
      const auto hang_begins = [&] { return head_hung_ && !hang_passes_time_; };
      bool passing = false;  // this client's wait let time pass
      for (;;) {
        if (!changed_.wait_for(lock, milliseconds(kPollMs), [&] { return block_exists() || hang_begins(); })) {
          if (!peer_gone(socket)) continue;
          if (passing && hang_passes_time_) {  // it left: the next client's wait decides
            hang_passes_time_ = false;
            hang_pass_.reset();
          }
          return;
        }
        if (block_exists()) break;
        // This client waits on a hung head (its request is in): time passes for it.
        hang_passes_time_ = passing = true;
        if (config_.clock) hang_pass_ = config_.clock->pass_time();
      }
      if (stopping_) return;
      if (generation != generation_ || status_.state == TlsState::error) {
        lock.unlock();
        const auto why = generation != generation_ ? StreamRefusal::aborted : StreamRefusal::unknown_scan;
        send_empty(socket, static_cast<std::uint32_t>(why), dev::tls::kFlagError);
        return;
      }
      if (ready_ && b > status_.block_count) {  // a resume past the end asked while scanning
        lock.unlock();
        send_empty(socket, static_cast<std::uint32_t>(StreamRefusal::past_end), dev::tls::kFlagError);
        return;
      }
      end = ready_ && b == status_.block_count;
      cloud = cloud_;
      available = points_ready_;
    }
    frame.clear();
    if (end) {
      dev::tls::encode_empty_frame(b, dev::tls::kFlagEnd, frame);
    } else {
      const std::size_t first = static_cast<std::size_t>(b) * per_block;
      dev::tls::encode_frame(b, 0, *cloud, first, std::min(per_block, available - first), frame);
    }
    if (sent == cut_after) frame.resize(frame.size() / 2);  // a cut in the middle of a frame
    if (sent == garbage_after) {
      frame.resize(64);
      for (std::size_t i = 0; i < frame.size(); ++i) frame[i] = static_cast<std::uint8_t>(0x5A + 37 * i);
    }
    if (!socket.write_all(frame, kSendTimeout) || sent == cut_after || sent == garbage_after) return;
    if (!end) {
      ++blocks_sent_;
      continue;
    }
    std::lock_guard lock(mutex_);
    if (generation == generation_ && status_.state == TlsState::transferring) {
      status_.state = TlsState::idle;
      publish_locked();
    }
    return;
  }
}

}  // namespace

std::uint64_t unit_scan_seed(std::uint64_t seed, std::uint16_t scan_id) { return derive_seed(seed, scan_id); }

Result<std::unique_ptr<TlsUnitSimulator>> TlsUnitSimulator::start(const TriangleMesh& mesh_world, const WorldState& world,
                                                                 const TlsUnitSimulatorConfig& config) {
  auto simulator = std::make_unique<TlsUnitSimulatorImpl>(mesh_world, world, config);
  if (auto st = simulator->init(); !st) return st.error();
  return std::unique_ptr<TlsUnitSimulator>(std::move(simulator));
}

}  // namespace tlsbim::sim
