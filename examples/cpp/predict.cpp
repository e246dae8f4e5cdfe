// A 1 kHz control loop on the tendon-ik C API from C++, with two threads
// predicting from one model handle at once (the handle is immutable).
//
//   predict MODEL.json TARGETS.csv EXPECTED.csv [ITERATIONS]
//
// As examples/c/predict.c: loads a model written by `tendon-ik train`, runs
// ITERATIONS ticks of 1 ms (default 500) on the rows of TARGETS.csv and
// checks every prediction bit for bit against the CLI's (`tendon-ik predict`
// output in EXPECTED.csv). Exits 1 on any mismatch or error.
//
//   c++ -O2 -std=c++17 -Iinclude examples/cpp/predict.cpp target/debug/libtendon_ik_c.a -lpthread -ldl -lm -o predict_cpp
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "tendon_ik.h"

namespace {

// Owns a model handle; the error message becomes an exception.
struct Model {
    std::unique_ptr<TikModel, decltype(&tik_model_free)> handle{nullptr, &tik_model_free};

    explicit Model(const char* path) {
        TikModel* m = nullptr;
        TikError* err = nullptr;
        if (tik_model_load(path, &m, &err) != TIK_STATUS_OK) {
            std::string msg = tik_error_message(err);
            tik_error_free(err);
            throw std::runtime_error(msg);
        }
        handle.reset(m);
    }
    size_t n_inputs() const { return tik_model_n_inputs(handle.get()); }
    size_t n_outputs() const { return tik_model_n_outputs(handle.get()); }
    TikStatus predict(const double* in, double* out) const {
        return tik_model_predict(handle.get(), in, n_inputs(), out, n_outputs());
    }
};

// The first `n_cols` numbers of every row of a CSV with a header line.
std::vector<double> read_csv(const std::string& path, size_t n_cols, size_t& rows) {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot open " + path);
    std::string line;
    std::getline(f, line);
    std::vector<double> v;
    rows = 0;
    while (std::getline(f, line)) {
        std::stringstream s(line);
        std::string cell;
        for (size_t j = 0; j < n_cols; j++) {
            if (!std::getline(s, cell, ',')) throw std::runtime_error(path + ": short row");
            v.push_back(std::strtod(cell.c_str(), nullptr));
        }
        rows++;
    }
    return v;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: %s MODEL.json TARGETS.csv EXPECTED.csv [ITERATIONS]\n", argv[0]);
        return 2;
    }
    long iterations = argc > 4 ? std::atol(argv[4]) : 500;
    try {
        const Model model(argv[1]);
        const size_t n_in = model.n_inputs(), n_out = model.n_outputs();
        size_t rows = 0, rows_expected = 0;
        const auto targets = read_csv(argv[2], n_in, rows);
        const auto expected = read_csv(argv[3], n_out, rows_expected);
        if (rows == 0 || rows != rows_expected) throw std::runtime_error("row counts differ");

        std::atomic<long> mismatches{0};
        std::atomic<bool> failed{false};
        // Thread 0 keeps the 1 kHz schedule; thread 1 predicts flat out on the
        // same handle, so the loop runs beside a concurrent reader.
        auto loop = [&](int id) {
            using clock = std::chrono::steady_clock;
            auto tick = clock::now();
            double out[16];
            for (long i = 0; i < iterations; i++) {
                size_t r = static_cast<size_t>(i + id * 7) % rows;
                if (model.predict(&targets[r * n_in], out) != TIK_STATUS_OK) failed = true;
                if (std::memcmp(out, &expected[r * n_out], n_out * sizeof(double)) != 0) mismatches++;
                if (id == 0) {
                    tick += std::chrono::milliseconds(1);
                    std::this_thread::sleep_until(tick);
                }
            }
        };
        auto t0 = std::chrono::steady_clock::now();
        std::thread reader(loop, 1);
        loop(0);
        reader.join();
        double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::printf("c++: %ld ticks at 1 kHz in %.3f s with a concurrent reader: %ld mismatches against the CLI (tendon-ik %s)\n",
                    iterations, wall_s, mismatches.load(), tik_version());
        return (mismatches == 0 && !failed) ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
}
