# Print an optspec for argparse to handle cmd's options that are independent of any subcommand.
function __fish_imu_dumper_global_optspecs
    string join \n h/help V/version
end

function __fish_imu_dumper_needs_command
    # Figure out if the current invocation already has a command.
    set -l cmd (commandline -opc)
    set -e cmd[1]
    argparse -s (__fish_imu_dumper_global_optspecs) -- $cmd 2>/dev/null
    or return
    if set -q argv[1]
        # Also print the command, so this can be used to figure out what it is.
        echo $argv[1]
        return 1
    end
    return 0
end

function __fish_imu_dumper_using_subcommand
    set -l cmd (__fish_imu_dumper_needs_command)
    test -z "$cmd"
    and return 1
    contains -- $cmd[1] $argv
end

complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -s V -l version -d 'Print version'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "calibrate" -d 'Calibrate accelerometer and gyroscope from IMUCalibDumper files (drop-in for imu_tk2\'s test_imu_calib)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "apply" -d 'Apply a calibration to acc/gyr files, writing calibrated m/s^2 and rad/s'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "simulate" -d 'Write a simulated recording with known sensor errors to files, a serial port or a new pseudo-terminal (the simulated IMU)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "record" -d 'Record an IMU over a serial link until Ctrl-C / SIGTERM / SIGHUP, write the acc/gyr files losslessly, then calibrate'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "recover" -d 'Turn the crash journal of an interrupted recording back into its acc/gyr files'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "ports" -d 'List serial ports with USB ids, serial numbers and stable /dev/serial/by-id names'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "demo" -d 'Simulated IMU + recorder + calibration end to end on a pseudo-terminal: no hardware needed'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "watch" -d 'Follow a running recording session from any terminal (over SSH too): the live display `record` draws, then its summary; JSON lines without a terminal or with --json'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "status" -d 'Print the current state of a running recording session once (or say that none runs)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "evaluate" -d 'Judge calibrations on closed-loop test recordings (start and end still, same orientation): final orientation and velocity errors, against the uncalibrated baseline'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "noise" -d 'Noise model of a long still recording: overlapping Allan deviation per axis, white-noise density, bias random walk and bias instability in SI units, a log-log plot, and Kalibr\'s imu.yaml'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "check-config" -d 'Check a configuration file of `record` and print the settings `record` would use (exit 78 when it is not valid)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "udev-rule" -d 'Print the udev rule that gives the USB serial adapter at --port a stable name (/dev/imu0), for /etc/udev/rules.d/99-imu-dumper.rules'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "completions" -d 'Print the shell completions of imu-dumper (for a shell without the package\'s)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "man" -d 'Write the man pages (imu-dumper.1 and one page per command) into a folder (for a system without the package\'s)'
complete -c imu-dumper -n "__fish_imu_dumper_needs_command" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l acc-file -l acc_file -d 'Accelerometer file (IMUCalibDumper format: `t x y z` per line)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l gyr-file -l gyr_file -d 'Gyroscope file (same format and timestamps)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l imu-file -l imu_file -d 'One file with both sensors instead of --acc-file and --gyr-file: a line per sample (t,ax,ay,az,gx,gy,gz; comma, semicolon, tab or space separated; a header line, extra columns and gzip allowed). Outputs: <FILE>.acc.<suffix>, <FILE>.gyr.<suffix>, <FILE>.<suffix>.json' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l columns -d 'Columns of the one-file log in order, with record\'s names: t, ax, ay, az, gx, gy, gz, temp, or _ to skip one (t,ax,ay,az,gx,gy,gz,_). Default: from its header line (names such as timestamp, acc_x, gyro_x, field.linear_acceleration.x are recognised), else t,ax,ay,az,gx,gy,gz for 7 or more numbers a line and ax,ay,az,gx,gy,gz (no time) for 6' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l time-unit -d 'Unit of the one-file log\'s time column: s, ms, us or ns. Default: the unit its header names (`time [ms]`, timestamp_ns; ROS\'s %time and field.header.stamp: ns), else s' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l rate -d 'Sample rate [Hz] of a one-file log without a time column: sample i is at i/HZ s. Refused with a time column. Unlike --gyr-dt, which only fixes the gyroscope\'s integration step, this gives every sample its time' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l bag -d 'A ROS bag instead of text files: a ROS 2 bag (its folder, its metadata.yaml, or one .mcap/.db3 file, zstd-compressed or not) or a ROS 1 .bag; sensor_msgs/Imu in SI units, so the nominal scales are 1 (m/s^2, rad/s) unless given. Outputs: <BAG>.acc.<suffix>, <BAG>.gyr.<suffix>, <BAG>.<suffix>.json' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l topic -d 'The bag\'s sensor_msgs/Imu topic to read. Default: its only Imu topic (with several, the error lists them with their message counts and rates)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l stamp -d 'The time of a sample: the message\'s header stamp, or the time the bag received it (for drivers whose stamps are unusable)' -r -f -a "header\t'header.stamp of each message'
receive\t'The receive (record) time the bag stores with each message'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l mag-file -l mag_file -d 'The session\'s magnetometer file (`t mx my mz` a line, the clock of the acc and gyr files): also calibrate the magnetometer (hard and soft iron, its rotation to the accelerometer\'s frame, the field\'s norm and dip). Output: <FILE>.<suffix>' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l mag-field-ut -d 'The field\'s strength at the site in µT (e.g. from the World Magnetic Model): the report and `apply` give the field in µT; without it, in the magnetometer\'s raw units' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l g-mag -l g_mag -d 'Local gravity magnitude [m/s^2]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l init-interval-duration -l init_interval_duration -d 'Duration of the initial still interval t_init [s]. The calibrator uses the first still stretch at least this long' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l gyr-dt -l gyr_dt -d 'Fixed gyroscope sample period [s]; -1 (or any value <= 0): from the timestamps' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l nominal-1g-norm -l nominal_1g_norm -d 'Raw accelerometer norm of 1 g [counts] (datasheet), used as an initial guess. Default: derived from the data (ellipsoid fit of the poses); imu_tk2\'s default is 16384' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l alpha -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l min-num-intervals -l min_num_intervals -d 'Minimum number of usable static intervals (hard limit; below 36 the result carries a warning)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l interval-n-samples -l interval_n_samples -d 'Minimum samples per static interval [samples]; when set, the first N samples of each interval are used, as imu_tk2 does. Default: 1 s of samples at the measured rate, and all samples of each interval used (as 0.1 s block means)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l win-n-samples -l win_n_samples -d 'Static-detector window [samples, odd, >= 11]. Default: 1 s at the measured rate (101 at 100 Hz, IMU-TK\'s fixed value)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l max-iter -l max_iter -d 'Solver iteration limit per solve' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l acc-use-means -l acc_use_means -d 'Use one mean residual per static interval in the accelerometer stage [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l opt-gyr-b -l opt_gyr_b -d 'Estimate the gyroscope bias from all static intervals (closed form) instead of the initial interval [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l use-acc-G -l use_acc_G -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l use-gyr-G -l use_gyr_G -d 'Estimate the acceleration-sensitive gyroscope bias G (implies opt_gyr_b): w = T K (r - b - G a), a = calibrated accelerometer reading [m/s^2], G in raw gyro counts per m/s^2 [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l init-acc-bias -l init_acc_bias -d 'Initial accelerometer bias, every axis [counts]. Default: derived from the data (imu_tk2\'s default is 1)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l init-gyr-scale -l init_gyr_scale -d 'Initial gyroscope scale [rad/s per count]. Default: derived from the data (imu_tk2\'s default is 250*pi/(2*180*16384))' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l acc-bias-bound -l acc_bias_bound -d 'Bound each accelerometer bias to +-2*| ||mean(initial interval)|| - nominal_1g_norm | as imu_tk2\'s C++ code does [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l legacy-spans -l legacy_spans -d 'IMU-TK\'s gyroscope integration spans and constant bias (for comparison only: biased scale on hand-held data) [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l suffix -d 'Suffix of the output files: <acc_file>.<suffix>, <gyr_file>.<suffix>, <acc_file>.<suffix>.json' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l out-dir -d 'Write the outputs into this folder instead of next to the input files (the file names stay <acc file name>.<suffix> and so on)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l ini -d 'Also write the robotology event-driven ini (ACC_BIAS, ACC_GAIN, ...) to this path' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l ini-g-line -d 'With --ini and a non-zero G: add the extra line GYR_ACC_SENS (...) instead of failing' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l plot -d 'Write an SVG plot of the calibrated accelerometer norm with the static intervals shaded' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l intrinsics-yaml -d 'Also write the intrinsics in the form of Kalibr\'s scale-misalignment IMU model (M, A, C_gyro_i and biases, in Kalibr\'s results layout) to this YAML file. Kalibr\'s measurements are in SI units: the file relates true values to raw counts times a nominal scale (the mean calibrated scale, m/s^2 and rad/s per count), written into the file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l verbose -d 'Print solver progress and stage details [true|false] (imu_tk2\'s default: true)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -l timing -d 'Print the time spent in each phase to stderr'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand calibrate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l params -d 'The accelerometer and gyroscope parameter files (IMU-TK layout), and the magnetometer\'s (with --mag-file)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l mag-file -l mag_file -d 'The magnetometer file to calibrate with the third parameter file: writes <PREFIX>mag, the field in the accelerometer\'s frame (µT with --mag-field-ut, else raw units)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l mag-field-ut -d 'The field\'s strength at the site in µT: <PREFIX>mag is scaled to it' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l acc-file -l acc_file -d 'Accelerometer file of the recording (IMUCalibDumper format)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l gyr-file -l gyr_file -d 'Gyroscope file of the recording' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l imu-file -l imu_file -d 'One file with both sensors instead of --acc-file and --gyr-file (as for calibrate): writes <PREFIX>imu in its layout, the triads calibrated and everything else as it was' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l columns -d 'Columns of the one-file log in order, with record\'s names: t, ax, ay, az, gx, gy, gz, temp, or _ to skip one (t,ax,ay,az,gx,gy,gz,_). Default: from its header line (names such as timestamp, acc_x, gyro_x, field.linear_acceleration.x are recognised), else t,ax,ay,az,gx,gy,gz for 7 or more numbers a line and ax,ay,az,gx,gy,gz (no time) for 6' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l time-unit -d 'Unit of the one-file log\'s time column: s, ms, us or ns. Default: the unit its header names (`time [ms]`, timestamp_ns; ROS\'s %time and field.header.stamp: ns), else s' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l rate -d 'Sample rate [Hz] of a one-file log without a time column: sample i is at i/HZ s. Refused with a time column. Unlike --gyr-dt, which only fixes the gyroscope\'s integration step, this gives every sample its time' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l bag -d 'Not read by apply: a calibrated bag is not written. Calibrate with --bag, then apply the parameters in your ROS pipeline (or to a text export of the bag)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -l out -d 'Output prefix: writes <PREFIX>acc and <PREFIX>gyr (with --imu-file: <PREFIX>imu; a trailing `/` makes it a folder)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand apply" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l session -d 'What to record: a calibration session, a closed-loop test recording, or a still one' -r -f -a "calibration\t'A calibration session: t_init still, then the poses'
test\t'A closed-loop test recording for `evaluate`: still, six full turns, still'
still\t'A level IMU lying still for --duration seconds, for `noise`'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l rate -d 'Sample rate [Hz]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l seed -d 'Random seed (everything is reproducible from it)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l poses -d 'Number of poses (calibration session)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l acc-file -l acc_file -d 'Output accelerometer file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l gyr-file -l gyr_file -d 'Output gyroscope file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l imu-file -l imu_file -d 'Write one file with both sensors instead of --acc-file and --gyr-file: a header line, then t,ax,ay,az,gx,gy,gz comma separated (the truth, with --truth, in <FILE>.acc.truth and <FILE>.gyr.truth)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l mag-file -l mag_file -d 'Also write the magnetometer\'s samples (the simulated MPU-9250\'s AK8963: 100 Hz, raw counts of 0.15 uT) to this file, in the layout and on the clock of the acc/gyr files. Not streamed with --port / --pty' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l mag-disturbed-holds -d 'Number of calibration poses, drawn from the seed, held over nearby iron: the magnetometer sees 15 % to 40 % of the Earth\'s field added during those holds' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l duration -d 'Length of a still recording (--session still) [s]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l acc-noise-density -d 'Accelerometer white noise, as the Allan white-noise coefficient (Kalibr\'s accelerometer_noise_density) [m/s^2/sqrt(Hz)]; replaces the simulated part\'s' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l acc-random-walk -d 'Accelerometer bias random walk (Kalibr\'s accelerometer_random_walk) [m/s^3/sqrt(Hz)]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l gyr-noise-density -d 'Gyroscope white noise (Kalibr\'s gyroscope_noise_density) [rad/s/sqrt(Hz)]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l gyr-random-walk -d 'Gyroscope bias random walk (Kalibr\'s gyroscope_random_walk) [rad/s^2/sqrt(Hz)]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l unit-seed -d 'Seed of the simulated unit (its scale, misalignment and bias errors), default --seed: sessions with the same unit seed and different --seed are one IMU recorded several times (calibration trials and test recordings for `evaluate`)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l stamp-resolution -d 'Write the timestamps truncated to this resolution [s], as a logger with a coarse clock does (10 ms stamps at 200 Hz: two samples a stamp); `calibrate` rebuilds the sample times' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l port -d 'Stream to this serial port (or pty slave) instead of writing files' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l speed -d 'Replay speed when streaming (times real time)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l noise-scale -d 'Multiply the simulated noise densities and bias random walks (0: noise-free)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l error-scale -d 'Multiply the simulated unit\'s error ranges (gain errors, axis tilts, biases)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l format -d 'Wire format to send' -r -f -a "text\t'ASCII lines of numbers, as an Arduino/ESP32 sketch prints them'
witmotion\t'WitMotion / HiWonder 11-byte binary frames (raw int16 counts)'
mavlink\t'MAVLink v2 RAW_IMU messages of the raw counts and a heartbeat a second, from a simulated autopilot that answers rate requests'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l columns -d 'Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_` sends 0, `t` is the device time, `temp` the temperature in deg C, `mx,my,mz` sends `_`: the simulated IMU has no magnetometer)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l time-unit -d 'Text format: unit of the `t` column' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l autopilot-answer -d '--format mavlink: how the simulated autopilot answers a rate request (MAV_CMD_SET_MESSAGE_INTERVAL) when streaming' -r -f -a "accept\t'MAV_RESULT_ACCEPTED, and the rate changes'
refuse\t'MAV_RESULT_DENIED'
silent\t'No answer at all'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l stream-rate -d '--format mavlink: the simulated autopilot\'s RAW_IMU rate before any request [Hz] (every --rate-th sample it rounds to). Default: every sample' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l no-time -d 'With --imu-file: no time column (ax,ay,az,gx,gy,gz); read it back with --rate'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l truth -d 'Also write the true parameters as <acc_file>.truth and <gyr_file>.truth (IMU-TK layout)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -l pty -d 'Create a pseudo-terminal, print its path, and stream to it'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand simulate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l config -d 'Configuration file (TOML; see config/imu-dumper.toml). Default: /etc/imu-dumper/config.toml when it exists. Options given here override the file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l port -d 'Serial device, preferably a stable name (/dev/serial/by-id/..., or a udev symlink). Required here or as `port.path` in the configuration file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l baud -d 'Line rate [bit/s] (ignored by pseudo-terminals)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l data-bits -d 'Data bits: 5, 6, 7 or 8' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l parity -d 'Parity: none, odd or even' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l stop-bits -d 'Stop bits: 1 or 2' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l flow -d 'Flow control: none, software or hardware' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l wait-device -d 'Wait up to this long [s] for the device to appear before giving up (0: fail at once; inf: as long as it takes). A service started at boot may come up before the IMU is plugged in' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l unplugged-timeout -d 'A device unplugged for longer than this [s] ends the session: everything recorded is written and calibrated (0: wait for it forever)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l lock-dir -d 'Folder of the UUCP lock files (LCK..ttyUSB0) that keep a second recorder, and serial tools such as minicom, picocom and screen, off the device while it is recorded (a busy device: exit 75). Default: /run/lock (/var/lock where /run/lock does not exist)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l format -d 'Wire format of the IMU stream. `auto` recognises text lines, WitMotion frames or MAVLink frames from the first bytes (three lines of at least six numbers, or three frames in a row) and says which; text then uses --columns and --time-unit, MAVLink --imu-index and --mavlink-message. Bytes that decode to nothing are diagnosed within about a second, with the option to try' -r -f -a "auto\t'Text lines, WitMotion frames or MAVLink frames, recognised from the first bytes'
text\t'ASCII lines of numbers (Arduino/ESP32 sketches)'
witmotion\t'WitMotion / HiWonder 11-byte binary frames (raw int16 counts)'
mavlink\t'MAVLink v1/v2 frames of a flight controller (PX4, ArduPilot): RAW_IMU, SCALED_IMU, SCALED_IMU2, SCALED_IMU3 or HIGHRES_IMU'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l columns -d 'Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_` ignores a column, `t` is the device time, `temp` a temperature in deg C, `mx,my,mz` a magnetometer: `_` in all three, or the three left off at the end of a line, is a line without a reading)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l time-unit -d 'Text format: unit of the `t` column' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l imu-index -d 'MAVLink: the IMU to record: the `id` field of RAW_IMU and HIGHRES_IMU; for SCALED_IMU 0, for SCALED_IMU2 1, for SCALED_IMU3 2' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l mavlink-message -d 'MAVLink: the IMU message to record (RAW_IMU, SCALED_IMU or HIGHRES_IMU). Default: the first that arrives for the IMU (said, with the others that arrive too)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l mavlink-rate -d 'MAVLink: ask the autopilot for the IMU message at this rate [Hz] (MAV_CMD_SET_MESSAGE_INTERVAL to the system of its HEARTBEAT); the rate received and its answer are reported, and its default interval is restored at the stop. Without it, the rate the autopilot sends is taken and said' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l acc-file -l acc_file -d 'Accelerometer output file (IMUCalibDumper format); parent folders are created. Without it (and --gyr-file), the session goes into a timestamped folder of --sessions-dir' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l gyr-file -l gyr_file -d 'Gyroscope output file' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l mag-file -l mag_file -d 'Magnetometer output file (IMUCalibDumper format, `t mx my mz` at the times of the samples the readings came with), written only when the stream carries readings (text columns mx,my,mz, WitMotion 0x54 frames, MAVLink xmag..zmag). Default: mag.txt beside the accelerometer file (in the session folder with --sessions-dir, where a relative path goes too)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l sessions-dir -d 'Write each session into a new timestamped folder here (acc.txt, gyr.txt, parameters, report, plot) and, after a successful calibration, point the `latest` link at it. Default: $STATE_DIRECTORY when systemd sets it' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l overwrite -d 'Replace existing acc/gyr files' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l write-retry-timeout -d 'When the files cannot be written at the stop (a full disk, a read-only or failing file system, a lost permission), keep every sample in memory and retry for this long [s] before writing them into --fallback-dir (a second Ctrl-C does that at once)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l fallback-dir -d 'Where the recording goes when its files cannot be written (a new folder per session). Best on another file system than the recording\'s. Default: the temporary folder ($TMPDIR, else /tmp) /imu-dumper-fallback' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l recover -d 'What to do with a crash journal of an earlier recording to the same files (with --sessions-dir: of earlier sessions in that folder)' -r -f -a "auto\t'Recover a journal left by an interrupted recording before starting'
never\t'Refuse to start while such a journal exists'
ask\t'Ask on a terminal (like `never` without one)'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l no-calibrate -d 'Only record: skip the calibration' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l g-mag -l g_mag -d 'Local gravity magnitude [m/s^2]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l init-interval-duration -l init_interval_duration -d 'Duration of the initial still interval t_init [s]. The calibrator uses the first still stretch at least this long' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l gyr-dt -l gyr_dt -d 'Fixed gyroscope sample period [s]; -1 (or any value <= 0): from the timestamps' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l nominal-1g-norm -l nominal_1g_norm -d 'Raw accelerometer norm of 1 g [counts] (datasheet), used as an initial guess. Default: derived from the data (ellipsoid fit of the poses); imu_tk2\'s default is 16384' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l alpha -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l min-num-intervals -l min_num_intervals -d 'Minimum number of usable static intervals (hard limit; below 36 the result carries a warning)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l interval-n-samples -l interval_n_samples -d 'Minimum samples per static interval [samples]; when set, the first N samples of each interval are used, as imu_tk2 does. Default: 1 s of samples at the measured rate, and all samples of each interval used (as 0.1 s block means)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l win-n-samples -l win_n_samples -d 'Static-detector window [samples, odd, >= 11]. Default: 1 s at the measured rate (101 at 100 Hz, IMU-TK\'s fixed value)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l max-iter -l max_iter -d 'Solver iteration limit per solve' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l acc-use-means -l acc_use_means -d 'Use one mean residual per static interval in the accelerometer stage [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l opt-gyr-b -l opt_gyr_b -d 'Estimate the gyroscope bias from all static intervals (closed form) instead of the initial interval [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l use-acc-G -l use_acc_G -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l use-gyr-G -l use_gyr_G -d 'Estimate the acceleration-sensitive gyroscope bias G (implies opt_gyr_b): w = T K (r - b - G a), a = calibrated accelerometer reading [m/s^2], G in raw gyro counts per m/s^2 [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l init-acc-bias -l init_acc_bias -d 'Initial accelerometer bias, every axis [counts]. Default: derived from the data (imu_tk2\'s default is 1)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l init-gyr-scale -l init_gyr_scale -d 'Initial gyroscope scale [rad/s per count]. Default: derived from the data (imu_tk2\'s default is 250*pi/(2*180*16384))' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l acc-bias-bound -l acc_bias_bound -d 'Bound each accelerometer bias to +-2*| ||mean(initial interval)|| - nominal_1g_norm | as imu_tk2\'s C++ code does [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l legacy-spans -l legacy_spans -d 'IMU-TK\'s gyroscope integration spans and constant bias (for comparison only: biased scale on hand-held data) [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l suffix -d 'Suffix of the calibration outputs' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l plot -d 'SVG plot of the calibrated accelerometer norm (relative paths: in the session folder with --sessions-dir)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l ini -d 'Also write the robotology event-driven ini (relative paths as for --plot)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l ini-g-line -d 'With --ini and a non-zero G: add the extra line GYR_ACC_SENS (...) instead of failing' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l t-wait -l t_wait -d 'Hold time of each pose [s] (the initial still period is --init_interval_duration)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l poses -d 'Most poses to collect: the session ends here, accuracy targets met or not' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l target-acc-ppm -d 'Target of the accelerometer\'s largest scale standard deviation [ppm] in the live calibration' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l target-gyr-ppm -d 'Target of the gyroscope\'s largest scale standard deviation [ppm] in the live calibration' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l min-poses -d 'Least number of poses before the accuracy targets can end the session (at most --poses)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l bell -d 'Ring the terminal bell when a hold is complete and it is time to turn [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l warmup -d 'Wait this long [s] before the initial still period starts (sensor warm-up)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l auto-stop -d 'Stop by itself once the live calibration meets both accuracy targets with at least --min-poses poses and good coverage, or at --poses [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -l log-level -d 'Log level (error, warn, info, debug, trace); RUST_LOG, when set, wins' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand record" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand recover" -l acc-file -l acc_file -d 'The accelerometer file of the interrupted recording (its journal is `<acc-file>.journal`)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand recover" -l gyr-file -l gyr_file -d 'The gyroscope file to write (default: the one the journal names)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand recover" -l mag-file -l mag_file -d 'The magnetometer file to write, when the journal holds readings (default: the one the journal names)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand recover" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand ports" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -l out-dir -d 'Where the recording and the calibration go' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -l speed -d 'Replay speed (times real time): the session carries device timestamps' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -l seed -d 'Random seed of the simulated unit and session' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -l format -d 'Wire format the simulated IMU sends (t,ax,ay,az,gx,gy,gz text lines in us, or WitMotion frames); the recorder recognises it as `record --format auto` does' -r -f -a "text\t'ASCII lines of numbers, as an Arduino/ESP32 sketch prints them'
witmotion\t'WitMotion / HiWonder 11-byte binary frames (raw int16 counts)'
mavlink\t'MAVLink v2 RAW_IMU messages of the raw counts and a heartbeat a second, from a simulated autopilot that answers rate requests'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -l lock-dir -d 'Folder of the UUCP lock file of the demo\'s pseudo-terminal, as for `record`. Default: /run/lock (/var/lock where /run/lock does not exist)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand demo" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -l socket -d 'The session\'s socket, instead of looking for it (/run/imu-dumper/NAME/watch.sock for the service)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -l sessions-dir -d 'Where the service keeps its sessions, for what the last one gave when none runs' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -l bell -d 'Ring the terminal\'s bell when a hold is complete (time to turn to the next pose)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -l json -d 'One JSON object per line (docs/watch.md); the default when standard output is not a terminal'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -l wait -d 'When no session runs, wait for the next one instead of exiting 69 at once'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand watch" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand status" -l socket -d 'The session\'s socket, instead of looking for it (/run/imu-dumper/NAME/watch.sock for the service)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand status" -l sessions-dir -d 'Where the service keeps its sessions, for what the last one gave when none runs' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand status" -l json -d 'One JSON object per line (docs/watch.md); the default when standard output is not a terminal'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand status" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l params -d 'A calibration to judge: accelerometer and gyroscope parameter files (IMU-TK layout). Repeatable' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l calib -d 'A calibration recording (acc and gyr files), calibrated here under each --option-sets entry. Repeatable' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l calib-imu -d 'A calibration recording in one file with both sensors (as calibrate\'s --imu-file; read with --columns, --time-unit and --rate). Repeatable; listed after the --calib ones' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l calib-bag -d 'A calibration recording in a ROS bag (as calibrate\'s --bag; read with --topic and --stamp). Repeatable; listed after the --calib-imu ones' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l option-sets -d 'Option sets for --calib, comma-separated: base, opt_gyr_b, acc_use_means, acc_use_means+opt_gyr_b, opt_gyr_b+use_gyr_G (the report\'s five, the default), or any `+`-joined combination of opt_gyr_b, acc_use_means and use_gyr_G. `base` is the calibration options given here (defaults otherwise)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l test -d 'A closed-loop test recording (acc and gyr files). Repeatable; at least one (or --test-imu)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l test-imu -d 'A closed-loop test recording in one file with both sensors. Repeatable; listed after the --test ones' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l test-bag -d 'A closed-loop test recording in a ROS bag. Repeatable; listed after the --test-imu ones' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l mag-params -d 'The magnetometer\'s parameter file of a --params calibration (the n-th belongs to the n-th --params). Repeatable' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l test-mag -d 'The magnetometer file of a test recording (the n-th belongs to the n-th test, counted over --test, then --test-imu): scores the compass heading against the gyroscope\'s and the field\'s spread. Repeatable' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l columns -d 'Columns of the one-file log in order, with record\'s names: t, ax, ay, az, gx, gy, gz, temp, or _ to skip one (t,ax,ay,az,gx,gy,gz,_). Default: from its header line (names such as timestamp, acc_x, gyro_x, field.linear_acceleration.x are recognised), else t,ax,ay,az,gx,gy,gz for 7 or more numbers a line and ax,ay,az,gx,gy,gz (no time) for 6' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l time-unit -d 'Unit of the one-file log\'s time column: s, ms, us or ns. Default: the unit its header names (`time [ms]`, timestamp_ns; ROS\'s %time and field.header.stamp: ns), else s' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l rate -d 'Sample rate [Hz] of a one-file log without a time column: sample i is at i/HZ s. Refused with a time column. Unlike --gyr-dt, which only fixes the gyroscope\'s integration step, this gives every sample its time' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l topic -d 'The bag\'s sensor_msgs/Imu topic to read. Default: its only Imu topic (with several, the error lists them with their message counts and rates)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l stamp -d 'The time of a sample: the message\'s header stamp, or the time the bag received it (for drivers whose stamps are unusable)' -r -f -a "header\t'header.stamp of each message'
receive\t'The receive (record) time the bag stores with each message'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l g-mag -l g_mag -d 'Local gravity magnitude [m/s^2]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l init-interval-duration -l init_interval_duration -d 'Duration of the initial still interval t_init [s]. The calibrator uses the first still stretch at least this long' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l gyr-dt -l gyr_dt -d 'Fixed gyroscope sample period [s]; -1 (or any value <= 0): from the timestamps' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l nominal-1g-norm -l nominal_1g_norm -d 'Raw accelerometer norm of 1 g [counts] (datasheet), used as an initial guess. Default: derived from the data (ellipsoid fit of the poses); imu_tk2\'s default is 16384' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l alpha -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l min-num-intervals -l min_num_intervals -d 'Minimum number of usable static intervals (hard limit; below 36 the result carries a warning)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l interval-n-samples -l interval_n_samples -d 'Minimum samples per static interval [samples]; when set, the first N samples of each interval are used, as imu_tk2 does. Default: 1 s of samples at the measured rate, and all samples of each interval used (as 0.1 s block means)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l win-n-samples -l win_n_samples -d 'Static-detector window [samples, odd, >= 11]. Default: 1 s at the measured rate (101 at 100 Hz, IMU-TK\'s fixed value)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l max-iter -l max_iter -d 'Solver iteration limit per solve' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l acc-use-means -l acc_use_means -d 'Use one mean residual per static interval in the accelerometer stage [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l opt-gyr-b -l opt_gyr_b -d 'Estimate the gyroscope bias from all static intervals (closed form) instead of the initial interval [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l use-acc-G -l use_acc_G -d 'Unused (accepted for imu_tk2 compatibility)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l use-gyr-G -l use_gyr_G -d 'Estimate the acceleration-sensitive gyroscope bias G (implies opt_gyr_b): w = T K (r - b - G a), a = calibrated accelerometer reading [m/s^2], G in raw gyro counts per m/s^2 [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l init-acc-bias -l init_acc_bias -d 'Initial accelerometer bias, every axis [counts]. Default: derived from the data (imu_tk2\'s default is 1)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l init-gyr-scale -l init_gyr_scale -d 'Initial gyroscope scale [rad/s per count]. Default: derived from the data (imu_tk2\'s default is 250*pi/(2*180*16384))' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l acc-bias-bound -l acc_bias_bound -d 'Bound each accelerometer bias to +-2*| ||mean(initial interval)|| - nominal_1g_norm | as imu_tk2\'s C++ code does [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l legacy-spans -l legacy_spans -d 'IMU-TK\'s gyroscope integration spans and constant bias (for comparison only: biased scale on hand-held data) [true|false]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l beta -d 'Madgwick filter gain [rad/s]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l g -d 'Gravity removed from the world-frame acceleration [m/s^2]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l discard -d 'Seconds at the start of each test given to the filter to converge (the IMU is still); velocity is integrated after them' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l still -d 'Length [s] of each test\'s initial still period, for the re-estimated gyroscope bias' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l baseline-acc-counts-per-g -d 'Uncalibrated baseline: accelerometer datasheet sensitivity [counts per g]. Default 16384; when every test recording is a bag (SI units), --g (1 count = 1 m/s^2)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l baseline-gyr-full-scale-dps -d 'Uncalibrated baseline: gyroscope datasheet full scale [deg/s for 32768 counts]. Default 250; when every test recording is a bag (SI units), 32768 rad/s in deg/s (1 count = 1 rad/s)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l baseline-acc-offset -d 'Uncalibrated baseline: accelerometer zero offset [counts] (32768 for unsigned counts)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l json -d 'Write every row (calibration, test, bias policy, both errors) and the parameters as JSON' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l csv -d 'Write every row as CSV' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -l plots -d 'Write the SVG plots into this folder: errors per trial and per option set (box plots, uncalibrated first) and the dispersion of every parameter across trials (histograms)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand evaluate" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l acc-file -l acc_file -d 'Accelerometer file of a still recording (IMUCalibDumper format; streamed, never held)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l gyr-file -l gyr_file -d 'Gyroscope file of the same recording' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l imu-file -l imu_file -d 'One file with both sensors instead of --acc-file and --gyr-file (as for calibrate; streamed once for both)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l columns -d 'Columns of the one-file log in order, with record\'s names: t, ax, ay, az, gx, gy, gz, temp, or _ to skip one (t,ax,ay,az,gx,gy,gz,_). Default: from its header line (names such as timestamp, acc_x, gyro_x, field.linear_acceleration.x are recognised), else t,ax,ay,az,gx,gy,gz for 7 or more numbers a line and ax,ay,az,gx,gy,gz (no time) for 6' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l time-unit -d 'Unit of the one-file log\'s time column: s, ms, us or ns. Default: the unit its header names (`time [ms]`, timestamp_ns; ROS\'s %time and field.header.stamp: ns), else s' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l rate -d 'Sample rate [Hz] of a one-file log without a time column: sample i is at i/HZ s. Refused with a time column. Unlike --gyr-dt, which only fixes the gyroscope\'s integration step, this gives every sample its time' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l bag -d 'A ROS bag of a still recording instead of text files (as for calibrate; streamed). Its messages are in SI units: the scales default to 1' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l topic -d 'The bag\'s sensor_msgs/Imu topic to read. Default: its only Imu topic (with several, the error lists them with their message counts and rates)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l stamp -d 'The time of a sample: the message\'s header stamp, or the time the bag received it (for drivers whose stamps are unusable)' -r -f -a "header\t'header.stamp of each message'
receive\t'The receive (record) time the bag stores with each message'"
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l params -d 'Calibration giving the SI scale of the raw counts (T K; biases do not matter here)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l acc-scale -d 'Or explicit scales: accelerometer [m/s^2 per count] (1 when the file is already in SI)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l gyr-scale -d 'Gyroscope [rad/s per count]' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l per-decade -d 'Averaging times per decade of tau' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l max-tau -d 'Longest averaging time [s] (default: a ninth of the recording, at least 8 independent clusters)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l json -d 'Write the curves and figures as JSON' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l plot -d 'Write a log-log SVG plot of both sensors with the fitted lines' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l kalibr -d 'Write Kalibr\'s imu.yaml: each figure of a sensor is the largest of the axes that show it (refused when none does)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -l rostopic -d 'The IMU topic written into imu.yaml' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand noise" -s h -l help -d 'Print help (see more with \'--help\')'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand check-config" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand udev-rule" -l port -d 'The adapter\'s serial port (/dev/ttyUSB0, a /dev/serial/by-id/ name, ...), plugged in' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand udev-rule" -l name -d 'The stable name the rule gives it: /dev/<NAME> (imu-dumper.service reads /dev/imu0; the template imu-dumper@NAME.service reads /dev/NAME)' -r
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand udev-rule" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand completions" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand man" -l out-dir -d 'The folder to write the pages into (created when missing)' -r -F
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand man" -s h -l help -d 'Print help'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "calibrate" -d 'Calibrate accelerometer and gyroscope from IMUCalibDumper files (drop-in for imu_tk2\'s test_imu_calib)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "apply" -d 'Apply a calibration to acc/gyr files, writing calibrated m/s^2 and rad/s'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "simulate" -d 'Write a simulated recording with known sensor errors to files, a serial port or a new pseudo-terminal (the simulated IMU)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "record" -d 'Record an IMU over a serial link until Ctrl-C / SIGTERM / SIGHUP, write the acc/gyr files losslessly, then calibrate'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "recover" -d 'Turn the crash journal of an interrupted recording back into its acc/gyr files'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "ports" -d 'List serial ports with USB ids, serial numbers and stable /dev/serial/by-id names'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "demo" -d 'Simulated IMU + recorder + calibration end to end on a pseudo-terminal: no hardware needed'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "watch" -d 'Follow a running recording session from any terminal (over SSH too): the live display `record` draws, then its summary; JSON lines without a terminal or with --json'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "status" -d 'Print the current state of a running recording session once (or say that none runs)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "evaluate" -d 'Judge calibrations on closed-loop test recordings (start and end still, same orientation): final orientation and velocity errors, against the uncalibrated baseline'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "noise" -d 'Noise model of a long still recording: overlapping Allan deviation per axis, white-noise density, bias random walk and bias instability in SI units, a log-log plot, and Kalibr\'s imu.yaml'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "check-config" -d 'Check a configuration file of `record` and print the settings `record` would use (exit 78 when it is not valid)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "udev-rule" -d 'Print the udev rule that gives the USB serial adapter at --port a stable name (/dev/imu0), for /etc/udev/rules.d/99-imu-dumper.rules'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "completions" -d 'Print the shell completions of imu-dumper (for a shell without the package\'s)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "man" -d 'Write the man pages (imu-dumper.1 and one page per command) into a folder (for a system without the package\'s)'
complete -c imu-dumper -n "__fish_imu_dumper_using_subcommand help; and not __fish_seen_subcommand_from calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help" -f -a "help" -d 'Print this message or the help of the given subcommand(s)'
