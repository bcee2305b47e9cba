//! lvcal's projected LM on the 54 NIST StRD problem-starts: one row per problem-start,
//! `name start solved evaluations min_lre termination`, tab-separated. Driven by bench/nist.sh.

fn main() {
    for o in lvcal::nist::fit_all() {
        let r = &o.report;
        let solved = u8::from(o.min_lre >= 4.0);
        println!(
            "{}\t{}\t{solved}\t{}\t{:.1}\t{}",
            o.problem.name,
            o.start,
            r.evaluations,
            o.min_lre,
            r.termination.brief()
        );
    }
}
