_imu__dumper() {
    local i cur prev opts cmd
    COMPREPLY=()
    if [[ "${BASH_VERSINFO[0]}" -ge 4 ]]; then
        cur="$2"
    else
        cur="${COMP_WORDS[COMP_CWORD]}"
    fi
    prev="$3"
    cmd=""
    opts=""

    for i in "${COMP_WORDS[@]:0:COMP_CWORD}"
    do
        case "${cmd},${i}" in
            ",$1")
                cmd="imu__dumper"
                ;;
            imu__dumper,apply)
                cmd="imu__dumper__subcmd__apply"
                ;;
            imu__dumper,calibrate)
                cmd="imu__dumper__subcmd__calibrate"
                ;;
            imu__dumper,check-config)
                cmd="imu__dumper__subcmd__check__subcmd__config"
                ;;
            imu__dumper,completions)
                cmd="imu__dumper__subcmd__completions"
                ;;
            imu__dumper,demo)
                cmd="imu__dumper__subcmd__demo"
                ;;
            imu__dumper,evaluate)
                cmd="imu__dumper__subcmd__evaluate"
                ;;
            imu__dumper,help)
                cmd="imu__dumper__subcmd__help"
                ;;
            imu__dumper,man)
                cmd="imu__dumper__subcmd__man"
                ;;
            imu__dumper,noise)
                cmd="imu__dumper__subcmd__noise"
                ;;
            imu__dumper,ports)
                cmd="imu__dumper__subcmd__ports"
                ;;
            imu__dumper,record)
                cmd="imu__dumper__subcmd__record"
                ;;
            imu__dumper,recover)
                cmd="imu__dumper__subcmd__recover"
                ;;
            imu__dumper,simulate)
                cmd="imu__dumper__subcmd__simulate"
                ;;
            imu__dumper,status)
                cmd="imu__dumper__subcmd__status"
                ;;
            imu__dumper,udev-rule)
                cmd="imu__dumper__subcmd__udev__subcmd__rule"
                ;;
            imu__dumper,watch)
                cmd="imu__dumper__subcmd__watch"
                ;;
            imu__dumper__subcmd__help,apply)
                cmd="imu__dumper__subcmd__help__subcmd__apply"
                ;;
            imu__dumper__subcmd__help,calibrate)
                cmd="imu__dumper__subcmd__help__subcmd__calibrate"
                ;;
            imu__dumper__subcmd__help,check-config)
                cmd="imu__dumper__subcmd__help__subcmd__check__subcmd__config"
                ;;
            imu__dumper__subcmd__help,completions)
                cmd="imu__dumper__subcmd__help__subcmd__completions"
                ;;
            imu__dumper__subcmd__help,demo)
                cmd="imu__dumper__subcmd__help__subcmd__demo"
                ;;
            imu__dumper__subcmd__help,evaluate)
                cmd="imu__dumper__subcmd__help__subcmd__evaluate"
                ;;
            imu__dumper__subcmd__help,help)
                cmd="imu__dumper__subcmd__help__subcmd__help"
                ;;
            imu__dumper__subcmd__help,man)
                cmd="imu__dumper__subcmd__help__subcmd__man"
                ;;
            imu__dumper__subcmd__help,noise)
                cmd="imu__dumper__subcmd__help__subcmd__noise"
                ;;
            imu__dumper__subcmd__help,ports)
                cmd="imu__dumper__subcmd__help__subcmd__ports"
                ;;
            imu__dumper__subcmd__help,record)
                cmd="imu__dumper__subcmd__help__subcmd__record"
                ;;
            imu__dumper__subcmd__help,recover)
                cmd="imu__dumper__subcmd__help__subcmd__recover"
                ;;
            imu__dumper__subcmd__help,simulate)
                cmd="imu__dumper__subcmd__help__subcmd__simulate"
                ;;
            imu__dumper__subcmd__help,status)
                cmd="imu__dumper__subcmd__help__subcmd__status"
                ;;
            imu__dumper__subcmd__help,udev-rule)
                cmd="imu__dumper__subcmd__help__subcmd__udev__subcmd__rule"
                ;;
            imu__dumper__subcmd__help,watch)
                cmd="imu__dumper__subcmd__help__subcmd__watch"
                ;;
            *)
                ;;
        esac
    done

    case "${cmd}" in
        imu__dumper)
            opts="-h -V --help --version calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 1 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__apply)
            opts="-h --params --mag_file --mag-file --mag-field-ut --acc_file --acc-file --gyr_file --gyr-file --imu_file --imu-file --columns --time-unit --rate --bag --out --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --params)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-field-ut)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --bag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --out)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__calibrate)
            opts="-h --acc_file --acc-file --gyr_file --gyr-file --imu_file --imu-file --columns --time-unit --rate --bag --topic --stamp --mag_file --mag-file --mag-field-ut --g_mag --g-mag --init_interval_duration --init-interval-duration --gyr_dt --gyr-dt --nominal_1g_norm --nominal-1g-norm --alpha --min_num_intervals --min-num-intervals --interval_n_samples --interval-n-samples --win_n_samples --win-n-samples --max_iter --max-iter --acc_use_means --acc-use-means --opt_gyr_b --opt-gyr-b --use_acc_G --use-acc-G --use_gyr_G --use-gyr-G --init_acc_bias --init-acc-bias --init_gyr_scale --init-gyr-scale --acc_bias_bound --acc-bias-bound --legacy_spans --legacy-spans --suffix --out-dir --ini --ini-g-line --plot --intrinsics-yaml --verbose --timing --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --bag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --topic)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --stamp)
                    COMPREPLY=($(compgen -W "header receive" -- "${cur}"))
                    return 0
                    ;;
                --mag-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-field-ut)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g-mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g_mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-interval-duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_interval_duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal-1g-norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal_1g_norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --alpha)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min-num-intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min_num_intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max-iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max_iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-use-means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_use_means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt-gyr-b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt_gyr_b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-acc-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_acc_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-gyr-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_gyr_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-acc-bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_acc_bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-gyr-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_gyr_scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-bias-bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_bias_bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy-spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy_spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --suffix)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --out-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --ini)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --ini-g-line)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --plot)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --intrinsics-yaml)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --verbose)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__check__subcmd__config)
            opts="-h --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__completions)
            opts="-h --help bash elvish fish powershell zsh"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__demo)
            opts="-h --out-dir --speed --seed --format --lock-dir --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --out-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --speed)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --seed)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --format)
                    COMPREPLY=($(compgen -W "text witmotion mavlink" -- "${cur}"))
                    return 0
                    ;;
                --lock-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__evaluate)
            opts="-h --params --calib --calib-imu --calib-bag --option-sets --test --test-imu --test-bag --mag-params --test-mag --columns --time-unit --rate --topic --stamp --g_mag --g-mag --init_interval_duration --init-interval-duration --gyr_dt --gyr-dt --nominal_1g_norm --nominal-1g-norm --alpha --min_num_intervals --min-num-intervals --interval_n_samples --interval-n-samples --win_n_samples --win-n-samples --max_iter --max-iter --acc_use_means --acc-use-means --opt_gyr_b --opt-gyr-b --use_acc_G --use-acc-G --use_gyr_G --use-gyr-G --init_acc_bias --init-acc-bias --init_gyr_scale --init-gyr-scale --acc_bias_bound --acc-bias-bound --legacy_spans --legacy-spans --beta --g --discard --still --baseline-acc-counts-per-g --baseline-gyr-full-scale-dps --baseline-acc-offset --json --csv --plots --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --params)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --calib)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --calib-imu)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --calib-bag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --option-sets)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --test)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --test-imu)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --test-bag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-params)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --test-mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --topic)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --stamp)
                    COMPREPLY=($(compgen -W "header receive" -- "${cur}"))
                    return 0
                    ;;
                --g-mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g_mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-interval-duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_interval_duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal-1g-norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal_1g_norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --alpha)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min-num-intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min_num_intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max-iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max_iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-use-means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_use_means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt-gyr-b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt_gyr_b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-acc-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_acc_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-gyr-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_gyr_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-acc-bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_acc_bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-gyr-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_gyr_scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-bias-bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_bias_bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy-spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy_spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --beta)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --discard)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --still)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --baseline-acc-counts-per-g)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --baseline-gyr-full-scale-dps)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --baseline-acc-offset)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --json)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --csv)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --plots)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help)
            opts="calibrate apply simulate record recover ports demo watch status evaluate noise check-config udev-rule completions man help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__apply)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__calibrate)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__check__subcmd__config)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__completions)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__demo)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__evaluate)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__help)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__man)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__noise)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__ports)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__record)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__recover)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__simulate)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__status)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__udev__subcmd__rule)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__help__subcmd__watch)
            opts=""
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 3 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__man)
            opts="-h --out-dir --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --out-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__noise)
            opts="-h --acc_file --acc-file --gyr_file --gyr-file --imu_file --imu-file --columns --time-unit --rate --bag --topic --stamp --params --acc-scale --gyr-scale --per-decade --max-tau --json --plot --kalibr --rostopic --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --bag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --topic)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --stamp)
                    COMPREPLY=($(compgen -W "header receive" -- "${cur}"))
                    return 0
                    ;;
                --params)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --per-decade)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max-tau)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --json)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --plot)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --kalibr)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --rostopic)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__ports)
            opts="-h --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__record)
            opts="-h --config --port --baud --data-bits --parity --stop-bits --flow --wait-device --unplugged-timeout --lock-dir --format --columns --time-unit --imu-index --mavlink-message --mavlink-rate --acc_file --acc-file --gyr_file --gyr-file --mag_file --mag-file --sessions-dir --overwrite --write-retry-timeout --fallback-dir --recover --no-calibrate --g_mag --g-mag --init_interval_duration --init-interval-duration --gyr_dt --gyr-dt --nominal_1g_norm --nominal-1g-norm --alpha --min_num_intervals --min-num-intervals --interval_n_samples --interval-n-samples --win_n_samples --win-n-samples --max_iter --max-iter --acc_use_means --acc-use-means --opt_gyr_b --opt-gyr-b --use_acc_G --use-acc-G --use_gyr_G --use-gyr-G --init_acc_bias --init-acc-bias --init_gyr_scale --init-gyr-scale --acc_bias_bound --acc-bias-bound --legacy_spans --legacy-spans --suffix --plot --ini --ini-g-line --t_wait --t-wait --poses --target-acc-ppm --target-gyr-ppm --min-poses --bell --warmup --auto-stop --log-level --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --config)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --port)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --baud)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --data-bits)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --parity)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --stop-bits)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --flow)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --wait-device)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --unplugged-timeout)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --lock-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --format)
                    COMPREPLY=($(compgen -W "auto text witmotion mavlink" -- "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu-index)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mavlink-message)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mavlink-rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --sessions-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --overwrite)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --write-retry-timeout)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --fallback-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --recover)
                    COMPREPLY=($(compgen -W "auto never ask" -- "${cur}"))
                    return 0
                    ;;
                --no-calibrate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g-mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --g_mag)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-interval-duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_interval_duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_dt)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal-1g-norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --nominal_1g_norm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --alpha)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min-num-intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min_num_intervals)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --interval_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win-n-samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --win_n_samples)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max-iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --max_iter)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-use-means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_use_means)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt-gyr-b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --opt_gyr_b)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-acc-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_acc_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use-gyr-G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --use_gyr_G)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-acc-bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_acc_bias)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init-gyr-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --init_gyr_scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-bias-bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_bias_bound)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy-spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --legacy_spans)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --suffix)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --plot)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --ini)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --ini-g-line)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --t-wait)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --t_wait)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --poses)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --target-acc-ppm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --target-gyr-ppm)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --min-poses)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --bell)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --warmup)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --auto-stop)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --log-level)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__recover)
            opts="-h --acc_file --acc-file --gyr_file --gyr-file --mag_file --mag-file --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__simulate)
            opts="-h --session --rate --seed --poses --acc_file --acc-file --gyr_file --gyr-file --imu_file --imu-file --no-time --mag_file --mag-file --mag-disturbed-holds --duration --acc-noise-density --acc-random-walk --gyr-noise-density --gyr-random-walk --unit-seed --truth --stamp-resolution --port --pty --speed --noise-scale --error-scale --format --columns --time-unit --autopilot-answer --stream-rate --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --session)
                    COMPREPLY=($(compgen -W "calibration test still" -- "${cur}"))
                    return 0
                    ;;
                --rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --seed)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --poses)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --imu_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag_file)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --mag-disturbed-holds)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --duration)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-noise-density)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --acc-random-walk)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-noise-density)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --gyr-random-walk)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --unit-seed)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --stamp-resolution)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --port)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --speed)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --noise-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --error-scale)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --format)
                    COMPREPLY=($(compgen -W "text witmotion mavlink" -- "${cur}"))
                    return 0
                    ;;
                --columns)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --time-unit)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --autopilot-answer)
                    COMPREPLY=($(compgen -W "accept refuse silent" -- "${cur}"))
                    return 0
                    ;;
                --stream-rate)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__status)
            opts="-h --socket --json --sessions-dir --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --socket)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --sessions-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__udev__subcmd__rule)
            opts="-h --port --name --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --port)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --name)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
        imu__subcmd__dumper__subcmd__watch)
            opts="-h --socket --json --sessions-dir --bell --wait --help"
            if [[ ${cur} == -* || ${COMP_CWORD} -eq 2 ]] ; then
                COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
                return 0
            fi
            case "${prev}" in
                --socket)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --sessions-dir)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                --bell)
                    COMPREPLY=($(compgen -f "${cur}"))
                    return 0
                    ;;
                *)
                    COMPREPLY=()
                    ;;
            esac
            COMPREPLY=( $(compgen -W "${opts}" -- "${cur}") )
            return 0
            ;;
    esac
}

if [[ "${BASH_VERSINFO[0]}" -eq 4 && "${BASH_VERSINFO[1]}" -ge 4 || "${BASH_VERSINFO[0]}" -gt 4 ]]; then
    complete -F _imu__dumper -o nosort -o bashdefault -o default imu-dumper
else
    complete -F _imu__dumper -o bashdefault -o default imu-dumper
fi
