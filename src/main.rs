fn main() {
    for n in seepdem::verify::NAMES {
        seepdem::verify::run(n).unwrap().print();
    }
}
